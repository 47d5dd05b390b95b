//! The line description (contract §4): bytes -> `Line::parse` against the built-in libraries,
//! then, for a valid line, the FE inputs check replay runs with mode matching
//! (`modes::check_line`) and the lookups the assembler and the report use.
#![no_main]

mod common;

use corrmon::config::Line;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let line = match Line::parse("fuzz_line.yaml", text, common::libs()) {
        Ok(line) => line,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let _ = corrmon::modes::check_line(&line, "fuzz_line.yaml").map_err(|e| e.to_string());
    let (Some(first), Some(last)) = (line.sections.first(), line.sections.last()) else {
        return;
    };
    let (a, b) = (first.start_m, last.end_m);
    for k in 0..=8 {
        let x = a + (b - a) * k as f64 / 8.0;
        if let Some(i) = line.section_at(x) {
            assert!(
                line.sections[i].contains(x),
                "section_at({x}) -> {i} does not contain it"
            );
        }
        let _ = line.position_at(x);
    }
    let _ = line.path_between(a, b);
    for s in &line.sections {
        let _ = (s.rails(), s.length_m(), s.radius_m());
    }
});
