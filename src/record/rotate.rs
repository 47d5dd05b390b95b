//! TEMPORARY stand-in (the real one comes from branch wip-rec).
use super::{QosProfile, Recorder, Result};
use crate::msg::RosMessage;
use std::path::PathBuf;
pub struct RotateOptions {
    pub dir: PathBuf,
    pub max_bytes: u64,
    pub max_duration_ns: u64,
    pub flush_interval_ns: u64,
}
pub struct RotatingRecorder {
    r: Recorder,
    dir: PathBuf,
    files: Vec<PathBuf>,
}
impl RotatingRecorder {
    pub fn create(opts: RotateOptions) -> Result<RotatingRecorder> {
        let _ = std::fs::create_dir_all(&opts.dir);
        let f = opts.dir.join("bag_0.mcap");
        Ok(RotatingRecorder {
            r: Recorder::create(&f, None)?,
            dir: opts.dir,
            files: vec![f],
        })
    }
    pub fn set_qos(&mut self, topic: &str, qos: QosProfile) -> Result<()> {
        self.r.set_qos(topic, qos)
    }
    pub fn write<T: RosMessage>(&mut self, topic: &str, l: u64, p: u64, m: &T) -> Result<()> {
        self.r.write(topic, l, p, m)
    }
    pub fn tick(&mut self, _now: u64) -> Result<()> {
        Ok(())
    }
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
    pub fn finish(self) -> Result<PathBuf> {
        self.r.finish()?;
        Ok(self.dir)
    }
}
