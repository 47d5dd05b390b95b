//! A passage's buffers back to the run's [`BufferPool`]: whoever consumes a passage gives its
//! sample and track buffers back, and the assembler takes the next passages' from there (a
//! fresh multi-megabyte buffer costs page faults comparable to the analysis of its samples).
//!
//! Role: the one place where `section` meets the shared buffer policy (`crate::buffers`);
//! the policy itself (best fit, bounded) is the pool's.

use super::passage::Passage;
use crate::buffers::BufferPool;

impl Passage {
    /// Gives the passage's sample and track buffers back to `pool` (its segments and track
    /// are emptied).
    pub fn recycle(&mut self, pool: &BufferPool) {
        pool.tracks().give(std::mem::take(&mut self.track));
        for g in self.segments.drain(..) {
            pool.samples().give(g.samples);
        }
    }
}

/// The assembler's [`BufferPool`] as a handle that takes consumed passages back
/// ([`super::Assembler::sample_pool`]); `give` is [`Passage::recycle`]. Cloning shares the
/// pool (it may be handed to other threads).
#[derive(Debug, Clone, Default)]
pub struct SamplePool(pub BufferPool);

impl SamplePool {
    /// Takes back the sample and track buffers of a consumed passage (its segments and track
    /// are emptied).
    pub fn give(&self, passage: &mut Passage) {
        passage.recycle(&self.0);
    }
}
