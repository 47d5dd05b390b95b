//! The node's ROS 2 parameters file: bytes -> `NodeParams::parse`; a valid file is flattened
//! for the parameter services and its derived values taken.
#![no_main]

use corrmon::node::params::NodeParams;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match NodeParams::parse(text, "fuzz_params.yaml") {
        Ok(p) => {
            let _ = p.flattened();
            let _ = p.line_path();
            let _ = p.interface();
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
