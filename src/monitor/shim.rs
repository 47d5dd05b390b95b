//! Temporary: the assembler API the monitor is written against, until section/ provides it.
use crate::buffers::BufferPool;
use crate::config::Line;
use crate::section::{Assembler, AssemblerOptions, Passage};

impl Assembler {
    pub fn with_pool(line: Line, opts: AssemblerOptions, _pool: BufferPool) -> Assembler {
        Assembler::new(line, opts)
    }
    pub fn tick(&mut self, _now_ns: u64) -> Vec<Passage> {
        Vec::new()
    }
}

impl Passage {
    pub fn recycle(&mut self, _pool: &BufferPool) {}
}
