//! Arbitrary bytes as a GPUDrive JSON document: parsing and validation must not panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scenarios::gpudrive::parse_scenario;

fuzz_target!(|data: &[u8]| {
    if let Ok(scenario) = parse_scenario(data) {
        let _ = scenario.validate();
    }
});
