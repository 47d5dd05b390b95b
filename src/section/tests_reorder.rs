//! Duplicate and out-of-order chunks are neither clock jumps nor new data: a repeated chunk is
//! dropped, a chunk overtaken by the next one is dropped and its gap stays; the sensor's time
//! axis does not move (it used to be shifted forward for good, cutting every later section at
//! the wrong place).

use super::tests::{ab1l, feed, steady};

fn chunk(k: usize, t0: f64) -> crate::msg::AccelChunk {
    // Samples that tell the chunks apart (a duplicate is recognised by its samples).
    ab1l(
        t0,
        0,
        1000.0,
        (0..100).map(|i| (k * 100 + i) as f32 * 1e-3).collect(),
    )
}

#[test]
fn duplicates_are_dropped_and_a_late_chunk_leaves_its_gap_without_a_clock_jump() {
    let clean = feed(
        steady,
        |_| false,
        50.0,
        0.1,
        300,
        |k, t0| vec![chunk(k, t0)],
    );
    let faulty = feed(
        steady,
        |_| false,
        50.0,
        0.1,
        300,
        |k, t0| match k {
            // Section A: chunk 50 twice.
            50 => vec![chunk(50, t0), chunk(50, t0)],
            // Section B: chunk 221 overtakes chunk 220.
            220 => vec![],
            221 => vec![chunk(221, t0), chunk(220, t0 - 0.1)],
            _ => vec![chunk(k, t0)],
        },
    );
    let (cp, fp) = (&clean.0, &faulty.0);
    assert_eq!(cp.len(), 2, "sections A and B");
    assert_eq!(fp.len(), 2);
    assert!(
        faulty.1.iter().all(|w| !w.contains("went back")),
        "no clock jump: {:?}",
        faulty.1
    );
    assert!(
        faulty.1.iter().any(|w| w.contains("(duplicate); dropped")),
        "{:?}",
        faulty.1
    );
    assert!(
        faulty
            .1
            .iter()
            .any(|w| w.contains("(out of order); dropped")),
        "{:?}",
        faulty.1
    );
    // Section A: the duplicate changed nothing.
    assert!(fp[0].complete, "{:?}", fp[0].issues);
    assert_eq!(fp[0].t_start, cp[0].t_start);
    assert_eq!(fp[0].t_end, cp[0].t_end);
    assert_eq!(fp[0].samples_used(), cp[0].samples_used());
    // Section B: the time axis did not move; the late chunk's place is a gap.
    assert_eq!(fp[1].t_start, cp[1].t_start);
    assert_eq!(fp[1].t_end, cp[1].t_end);
    assert!(!fp[1].complete);
    assert!(
        fp[1].issues.iter().any(|i| i.contains("gap")),
        "{:?}",
        fp[1].issues
    );
    assert_eq!(fp[1].samples_used() + 100, cp[1].samples_used());
}
