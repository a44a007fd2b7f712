//! The idle behaviour config from bytes: an error naming the line or field, or a config that
//! validates and round-trips through its own RON, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use visual_roadmap::idle::BehaviourConfig;

fuzz_target!(|data: &[u8]| {
    if let Ok(c) = BehaviourConfig::from_bytes(data) {
        c.validate().expect("a parsed config is valid");
        let back = BehaviourConfig::from_ron_str(&c.to_ron_string()).expect("its own RON parses");
        assert!(back == c, "to_ron_string -> from_ron_str changed the config");
    }
});
