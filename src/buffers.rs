//! One recycling policy for the large buffers that travel between the stages: raw message
//! bytes, decoded sample blocks, passage segments and chainage tracks.
//!
//! Role: plumbing below every stage. A buffer made on one thread and dropped on another makes
//! the allocator hand out fresh pages (page faults comparable to analysing the samples), so
//! consumers give buffers back and producers take them again. The driver (replay or node)
//! owns one [`BufferPool`] and passes clones of it down (clones share the shelves); nothing in
//! the crate keeps a process-global or thread-local store of buffers.
//!
//! The policy, the same for every kind: a shelf keeps at most [`Shelf::KEEP`] buffers and at
//! most [`Shelf::MAX_BYTES`] of capacity; `take(n)` hands out the smallest kept buffer that
//! holds `n` elements (cleared), else a new one with a quarter to spare (the next buffers of a
//! stream are a little longer); `give` keeps a buffer when there is room, else replaces the
//! smallest kept one if the given one is larger (a small buffer may never fit again).

use std::sync::{Arc, Mutex};

/// Buffers of one element type.
#[derive(Debug)]
pub struct Shelf<T> {
    kept: Mutex<Vec<Vec<T>>>,
}

impl<T> Default for Shelf<T> {
    fn default() -> Self {
        Shelf {
            kept: Mutex::new(Vec::new()),
        }
    }
}

impl<T> Shelf<T> {
    /// Buffers kept at most.
    pub const KEEP: usize = 64;
    /// Capacity kept at most, bytes (64 MB).
    pub const MAX_BYTES: usize = 64 << 20;

    fn bytes(v: &Vec<T>) -> usize {
        v.capacity() * std::mem::size_of::<T>().max(1)
    }

    /// An empty buffer with room for `n` elements.
    pub fn take(&self, n: usize) -> Vec<T> {
        let fit = self.kept.lock().ok().and_then(|mut kept| {
            (0..kept.len())
                .filter(|&i| kept[i].capacity() >= n)
                .min_by_key(|&i| kept[i].capacity())
                .map(|i| kept.swap_remove(i))
        });
        match fit {
            Some(mut v) => {
                v.clear();
                v
            }
            None => Vec::with_capacity(n + n / 4),
        }
    }

    /// Takes back a consumed buffer.
    pub fn give(&self, v: Vec<T>) {
        if v.capacity() == 0 || Self::bytes(&v) > Self::MAX_BYTES {
            return;
        }
        let Ok(mut kept) = self.kept.lock() else {
            return;
        };
        let total: usize = kept.iter().map(Self::bytes).sum();
        if kept.len() < Self::KEEP && total + Self::bytes(&v) <= Self::MAX_BYTES {
            kept.push(v);
        } else if let Some(i) = (0..kept.len()).min_by_key(|&i| kept[i].capacity()) {
            if kept[i].capacity() < v.capacity()
                && total - Self::bytes(&kept[i]) + Self::bytes(&v) <= Self::MAX_BYTES
            {
                kept[i] = v;
            }
        }
    }

    /// Buffers kept now.
    pub fn len(&self) -> usize {
        self.kept.lock().map(|k| k.len()).unwrap_or(0)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The shelves of a run, shared by every stage and thread that holds a clone.
#[derive(Debug, Clone, Default)]
pub struct BufferPool(Arc<Shelves>);

#[derive(Debug, Default)]
struct Shelves {
    bytes: Shelf<u8>,
    samples: Shelf<f32>,
    tracks: Shelf<crate::dsp::TrackPoint>,
}

impl BufferPool {
    pub fn new() -> BufferPool {
        BufferPool::default()
    }
    /// Raw message bytes.
    pub fn bytes(&self) -> &Shelf<u8> {
        &self.0.bytes
    }
    /// Decoded samples and passage segments.
    pub fn samples(&self) -> &Shelf<f32> {
        &self.0.samples
    }
    /// Densified chainage tracks (a passage's track, as the resampler takes it).
    pub fn tracks(&self) -> &Shelf<crate::dsp::TrackPoint> {
        &self.0.tracks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn take_gives_the_smallest_buffer_that_fits() {
        let s: Shelf<f32> = Shelf::default();
        s.give(Vec::with_capacity(100));
        s.give(Vec::with_capacity(1000));
        s.give(Vec::with_capacity(10_000));
        let v = s.take(500);
        assert_eq!(v.capacity(), 1000);
        assert!(v.is_empty());
        // Nothing holds 20 000: a new buffer with room to spare; the kept ones stay.
        let w = s.take(20_000);
        assert!(w.capacity() >= 25_000);
        assert_eq!(s.len(), 2);
    }

    #[test]
    fn a_full_shelf_keeps_the_larger_buffers() {
        let s: Shelf<u8> = Shelf::default();
        for _ in 0..Shelf::<u8>::KEEP {
            s.give(Vec::with_capacity(10));
        }
        s.give(Vec::with_capacity(5));
        assert_eq!(s.len(), Shelf::<u8>::KEEP);
        s.give(Vec::with_capacity(1000));
        assert_eq!(s.len(), Shelf::<u8>::KEEP);
        assert_eq!(s.take(999).capacity(), 1000);
    }

    #[test]
    fn capacity_is_bounded_in_bytes() {
        let s: Shelf<f32> = Shelf::default();
        let big = Shelf::<f32>::MAX_BYTES / 4 / 2 + 1;
        s.give(Vec::with_capacity(big));
        s.give(Vec::with_capacity(big));
        assert_eq!(
            s.len(),
            1,
            "two buffers over half the bound each: one is kept"
        );
    }

    #[test]
    fn clones_share_the_shelves() {
        let a = BufferPool::new();
        let b = a.clone();
        a.samples().give(Vec::with_capacity(64));
        assert_eq!(b.samples().len(), 1);
        assert_eq!(b.samples().take(10).capacity(), 64);
    }
}
