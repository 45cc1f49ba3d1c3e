//! Arbitrary bytes as one `Scenario` record: decoding and validation must not panic, and a
//! scenario that decodes must survive encode -> decode unchanged.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scenarios::{decode_scenario, encode_scenario};

fuzz_target!(|data: &[u8]| {
    if let Ok(scenario) = decode_scenario(data) {
        let again = decode_scenario(&encode_scenario(&scenario))
            .expect("a decoded scenario, encoded again, decodes");
        assert_eq!(again, scenario, "decode(encode(s)) != s");
    }
});
