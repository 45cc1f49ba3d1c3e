//! Arbitrary bytes as a TFRecord stream: framing, resynchronisation, then every good record
//! decoded as a `Scenario` and, when that succeeds, round-tripped through the encoder.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scenarios::tfrecord::RecordReader;
use scenarios::{decode_scenario, encode_scenario};

fuzz_target!(|data: &[u8]| {
    // Every item consumes at least one byte, except a final error or two: a reader that yields
    // more than this is looping, which is a bug too.
    let bound = data.len() + 2;
    let mut items = 0usize;
    for item in RecordReader::new(data) {
        items += 1;
        assert!(items <= bound, "RecordReader yielded more than {bound} items for {} bytes", data.len());
        let Ok(record) = item else { continue };
        if let Ok(scenario) = decode_scenario(&record.data) {
            let again = decode_scenario(&encode_scenario(&scenario))
                .expect("a decoded scenario, encoded again, decodes");
            assert_eq!(again, scenario, "decode(encode(s)) != s");
        }
    }
});
