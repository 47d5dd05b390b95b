//! Feed store write benchmark: W concurrent writers (threads, each its own connection, as
//! separate corrmon processes would have), each storing N alerts of its own run into the
//! store at URL; prints the alert writes per second (each an idempotent upsert in its own
//! transaction) and checks the count. Usage: feed_write_bench URL [WRITERS] [PER_WRITER].
//! Run by benches/feed_bench.sh.

use corrmon::feed::store::{AlertFilter, Store};
use corrmon::msg::CorrugationAlert;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let url = args
        .get(1)
        .expect("usage: feed_write_bench URL [WRITERS] [PER_WRITER]");
    let writers: u64 = args.get(2).map_or(8, |s| s.parse().expect("WRITERS"));
    let per: u64 = args.get(3).map_or(2000, |s| s.parse().expect("PER_WRITER"));
    let base = Store::open(url).expect("open").alerts(&AlertFilter {
        limit: i64::MAX,
        ..Default::default()
    });
    let before = base.map(|r| r.len()).unwrap_or(0);
    let t0 = std::time::Instant::now();
    std::thread::scope(|scope| {
        for w in 0..writers {
            scope.spawn(move || {
                let mut s = Store::open(url).expect("open");
                for i in 0..per {
                    let a = CorrugationAlert {
                        alert_id: format!(
                            "bench:{w}:{}:S{i:05}:inner",
                            t0.elapsed().as_nanos() as u64 / 1_000_000_000
                        ),
                        line_id: "bench".into(),
                        section_id: format!("S{i:05}"),
                        rail: "inner".into(),
                        level: 2,
                        summary: "benchmark alert".into(),
                        ..Default::default()
                    };
                    s.put_alert(&format!("bench:{w}"), &a, 0).expect("write");
                }
            });
        }
    });
    let dt = t0.elapsed().as_secs_f64();
    let after = Store::open(url)
        .expect("open")
        .alerts(&AlertFilter {
            limit: i64::MAX,
            ..Default::default()
        })
        .expect("read")
        .len();
    let n = writers * per;
    println!(
        "{writers} writers x {per} alerts: {n} writes in {dt:.2} s = {:.0} writes/s; rows added {}",
        n as f64 / dt,
        after - before
    );
    assert_eq!((after - before) as u64, n, "lost or duplicated writes");
}
