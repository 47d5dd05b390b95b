//! A rosbag2 SQLite storage file: bytes -> `bag_0.db3` of a rosbag2 directory whose
//! metadata.yaml names it (storage sqlite3) -> read and replayed as `mcap_replay` does.
#![no_main]

mod common;

const METADATA: &str = "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n  relative_file_paths:\n    - bag_0.db3\n";

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = common::scratch().join("db3_bag");
    std::fs::create_dir_all(&dir).expect("bag directory");
    std::fs::write(dir.join("metadata.yaml"), METADATA).expect("metadata.yaml");
    std::fs::write(dir.join("bag_0.db3"), data).expect("bag_0.db3");
    common::replay_bag(&dir);
});
