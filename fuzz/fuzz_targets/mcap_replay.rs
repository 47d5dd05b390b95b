//! An MCAP file end to end: bytes -> a file on tmpfs -> `ingest::open_bag` (record ceiling
//! 4 MiB) -> decoded messages -> the monitor (passages, analysis, judging), as replay runs it.
#![no_main]

mod common;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = common::write("bag.mcap", data);
    common::replay_bag(&path);
});
