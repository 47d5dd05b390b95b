//! Tidy: the architecture invariants that can be read off the source text, checked on the
//! source tree (in the manner of rust-analyzer's tidy tests). Each test reads `src/` with
//! `std::fs` from `CARGO_MANIFEST_DIR` and fails with every violation it found, one
//! `file:line` each: `fe/` and `dsp/` do no I/O and import neither bags, DDS nor config;
//! `unsafe` only in the files of `UNSAFE_ALLOWED` (those ARCHITECTURE.md lists), under
//! `#![deny(unsafe_code)]` in `lib.rs`; no source file over `MAX_LINES` lines; every file
//! starts with a `//!` paragraph; only `main.rs` exits the process. The `checks` tests run
//! the same rules on small trees built for them: each rule fires on a violating file and on
//! nothing in a compliant tree.

use std::path::PathBuf;

/// The only files that may contain `unsafe` (ARCHITECTURE.md lists the same ones).
const UNSAFE_ALLOWED: &[&str] = &["src/dsp/simd.rs"];

/// The longest a source file under `src/` may be, in lines (all lines counted).
const MAX_LINES: usize = 1000;

/// The pure layers: no I/O, no bags, DDS or configuration.
const PURE_DIRS: &[&str] = &["src/fe/", "src/dsp/"];

/// Forbidden in the non-test code of `PURE_DIRS`, each matched as a path or word (a pattern
/// that begins or ends with an identifier character must not continue an identifier there:
/// `File::` does not match `MtxFile::`). `std::io` covers `std::io::Write` and `use std::io;`;
/// a `use std::{..}` group naming `fs`, `io` or `net` is caught separately.
const FORBIDDEN_IN_PURE: &[&str] = &[
    "std::fs",
    "std::net",
    "std::io",
    "File::",
    "crate::ingest",
    "crate::record",
    "crate::config",
    "crate::node",
    "crate::pipeline",
    "crate::replay",
    "crate::monitor",
    "ros2_client",
    "rustdds",
    "tokio",
    "mcap",
    "rusqlite",
    "println!",
    "eprintln!",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Panics with `rule` and every violation, one per line, if there are any.
fn assert_clean(rule: &str, violations: Vec<String>) {
    if !violations.is_empty() {
        panic!(
            "tidy: {rule}: {} violation(s):\n  {}\n",
            violations.len(),
            violations.join("\n  ")
        );
    }
}

#[test]
fn pure_layers_do_no_io() {
    assert_clean(
        "src/fe/ and src/dsp/ do no I/O and import neither the bag, DDS nor config layers \
         (outside `#[cfg(test)] mod tests` and tests.rs files)",
        checks::pure_layers(&root()),
    );
}

#[test]
fn unsafe_only_in_allowed_files() {
    assert_clean(
        &format!("`unsafe` outside the allowed files {UNSAFE_ALLOWED:?}"),
        checks::unsafe_outside(&root(), UNSAFE_ALLOWED),
    );
}

#[test]
fn lib_denies_unsafe_code() {
    assert_clean(
        "src/lib.rs must carry `#![deny(unsafe_code)]`",
        checks::lib_denies_unsafe(&root()),
    );
}

#[test]
fn no_source_file_over_max_lines() {
    assert_clean(
        &format!("source files under src/ must not exceed {MAX_LINES} lines"),
        checks::long_files(&root(), MAX_LINES),
    );
}

#[test]
fn every_source_file_starts_with_a_doc_paragraph() {
    assert_clean(
        "every src/**/*.rs must start with a `//!` paragraph saying its role",
        checks::missing_module_docs(&root()),
    );
}

#[test]
fn only_main_exits_the_process() {
    assert_clean(
        "only src/main.rs maps errors to exit codes: `process::exit` elsewhere",
        checks::process_exit_outside_main(&root()),
    );
}

/// The rules, as functions of a crate root returning `file:line: what` strings.
mod checks {
    use super::{FORBIDDEN_IN_PURE, PURE_DIRS};
    use std::fs;
    use std::path::Path;

    /// One source file: its path relative to the crate root (with `/`) and its text.
    pub struct SourceFile {
        pub rel: String,
        pub text: String,
    }

    /// Every `.rs` file under `root/src`, sorted by path.
    pub fn source_files(root: &Path) -> Vec<SourceFile> {
        fn walk(root: &Path, dir: &Path, out: &mut Vec<SourceFile>) {
            let entries = fs::read_dir(dir)
                .unwrap_or_else(|e| panic!("tidy: cannot read {}: {e}", dir.display()));
            for entry in entries {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    walk(root, &path, out);
                } else if path.extension().is_some_and(|x| x == "rs") {
                    let text = fs::read_to_string(&path)
                        .unwrap_or_else(|e| panic!("tidy: cannot read {}: {e}", path.display()));
                    let rel = path.strip_prefix(root).unwrap();
                    let rel = rel
                        .components()
                        .map(|c| c.as_os_str().to_string_lossy())
                        .collect::<Vec<_>>()
                        .join("/");
                    out.push(SourceFile { rel, text });
                }
            }
        }
        let mut out = Vec::new();
        walk(root, &root.join("src"), &mut out);
        out.sort_by(|a, b| a.rel.cmp(&b.rel));
        assert!(
            !out.is_empty(),
            "tidy: no source files under {}/src",
            root.display()
        );
        out
    }

    fn is_ident(c: char) -> bool {
        c.is_alphanumeric() || c == '_'
    }

    /// The text with comments and the contents of string and character literals replaced by
    /// spaces, newlines kept (so line numbers stay): what is left is code. Rough but enough
    /// here: nested block comments, escapes, raw strings and lifetimes are handled.
    pub fn code_only(text: &str) -> String {
        let c: Vec<char> = text.chars().collect();
        let mut out = String::with_capacity(text.len());
        let blank = |ch: char| if ch == '\n' { '\n' } else { ' ' };
        let mut i = 0;
        while i < c.len() {
            let prev_ident = i > 0 && is_ident(c[i - 1]);
            if c[i] == '/' && c.get(i + 1) == Some(&'/') {
                while i < c.len() && c[i] != '\n' {
                    out.push(' ');
                    i += 1;
                }
            } else if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                let mut depth = 0;
                while i < c.len() {
                    if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                        depth += 1;
                        out.push_str("  ");
                        i += 2;
                    } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                        depth -= 1;
                        out.push_str("  ");
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        out.push(blank(c[i]));
                        i += 1;
                    }
                }
            } else if c[i] == 'r'
                && (!prev_ident || (c[i - 1] == 'b' && !(i > 1 && is_ident(c[i - 2]))))
                && matches!(c.get(i + 1), Some('"') | Some('#'))
            {
                // Raw string r"..", r#".."#: find the opening quote after the hashes.
                let mut j = i + 1;
                while c.get(j) == Some(&'#') {
                    j += 1;
                }
                if c.get(j) != Some(&'"') {
                    out.push(c[i]);
                    i += 1;
                    continue;
                }
                let hashes = j - i - 1;
                out.extend(&c[i..=j]);
                i = j + 1;
                while i < c.len() {
                    if c[i] == '"' && (1..=hashes).all(|k| c.get(i + k) == Some(&'#')) {
                        out.extend(&c[i..=i + hashes]);
                        i += hashes + 1;
                        break;
                    }
                    out.push(blank(c[i]));
                    i += 1;
                }
            } else if c[i] == '"' {
                out.push('"');
                i += 1;
                while i < c.len() && c[i] != '"' {
                    if c[i] == '\\' && i + 1 < c.len() {
                        out.push(' ');
                        i += 1;
                    }
                    out.push(blank(c[i]));
                    i += 1;
                }
                if i < c.len() {
                    out.push('"');
                    i += 1;
                }
            } else if c[i] == '\''
                && (!prev_ident || (c[i - 1] == 'b' && !(i > 1 && is_ident(c[i - 2]))))
            {
                // A character literal ('x', '\n', '\u{..}'), else a lifetime or label.
                let end = if c.get(i + 1) == Some(&'\\') {
                    (i + 3..c.len()).find(|&k| c[k] == '\'')
                } else if c.get(i + 2) == Some(&'\'') {
                    Some(i + 2)
                } else {
                    None
                };
                match end {
                    Some(end) => {
                        out.push('\'');
                        out.extend(std::iter::repeat_n(' ', end - i - 1));
                        out.push('\'');
                        i = end + 1;
                    }
                    None => {
                        out.push('\'');
                        i += 1;
                    }
                }
            } else {
                out.push(c[i]);
                i += 1;
            }
        }
        out
    }

    /// Byte offsets of `pat` in `hay` where it neither continues nor is continued by an
    /// identifier (checked only at an end of `pat` that is an identifier character).
    pub fn find_word(hay: &str, pat: &str) -> Vec<usize> {
        let first = pat.chars().next().unwrap();
        let last = pat.chars().next_back().unwrap();
        hay.match_indices(pat)
            .map(|(at, _)| at)
            .filter(|&at| {
                let before = hay[..at].chars().next_back();
                let after = hay[at + pat.len()..].chars().next();
                let continues = is_ident(first) && before.is_some_and(is_ident);
                let continued = is_ident(last) && after.is_some_and(is_ident);
                !(continues || continued)
            })
            .collect()
    }

    /// 1-based line of byte offset `at`.
    fn line_of(text: &str, at: usize) -> usize {
        text[..at].matches('\n').count() + 1
    }

    /// The code of `text` before its test module: everything from a `#[cfg(test)]` line
    /// followed (after further attributes) by an inline `mod tests {` is cut off. A
    /// `mod tests;` declaration cuts nothing (its file, tests.rs, is skipped by name).
    pub fn non_test_code(text: &str) -> String {
        let code = code_only(text);
        let lines: Vec<&str> = code.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if line.trim() != "#[cfg(test)]" {
                continue;
            }
            let next = lines[i + 1..]
                .iter()
                .map(|l| l.trim())
                .find(|l| !l.is_empty() && !l.starts_with("#["));
            let Some(next) = next else { continue };
            let item = ["pub(crate) ", "pub(super) ", "pub "]
                .iter()
                .find_map(|v| next.strip_prefix(v))
                .unwrap_or(next);
            if let Some(rest) = item.strip_prefix("mod tests") {
                if rest.trim_start().starts_with('{') {
                    return lines[..i].iter().map(|l| format!("{l}\n")).collect();
                }
            }
        }
        code
    }

    /// Violations of "the pure layers do no I/O and import neither bags, DDS nor config".
    pub fn pure_layers(root: &Path) -> Vec<String> {
        let mut out = Vec::new();
        for f in source_files(root) {
            if !PURE_DIRS.iter().any(|d| f.rel.starts_with(d)) || f.rel.ends_with("/tests.rs") {
                continue;
            }
            let code = non_test_code(&f.text);
            let mut hits: Vec<(usize, String)> = Vec::new();
            for pat in FORBIDDEN_IN_PURE {
                for at in find_word(&code, pat) {
                    hits.push((line_of(&code, at), format!("`{pat}`")));
                }
            }
            // `use std::{fs, io::Write}` and the like.
            for at in find_word(&code, "std::{") {
                let open = at + "std::".len();
                let mut depth = 0;
                let mut close = code.len();
                for (k, ch) in code[open..].char_indices() {
                    match ch {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                close = open + k;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                let group = &code[open..close];
                for name in ["fs", "io", "net"] {
                    for k in find_word(group, name) {
                        hits.push((line_of(&code, open + k), format!("`std::{{{name}}}`")));
                    }
                }
            }
            hits.sort();
            hits.dedup();
            out.extend(
                hits.into_iter()
                    .map(|(line, what)| format!("{}:{line}: {what}", f.rel)),
            );
        }
        out
    }

    /// Lines with the word `unsafe` in code (comments and literals ignored, test code
    /// included) in files not in `allowed`.
    pub fn unsafe_outside(root: &Path, allowed: &[&str]) -> Vec<String> {
        let mut out = Vec::new();
        for f in source_files(root) {
            if allowed.contains(&f.rel.as_str()) {
                continue;
            }
            let code = code_only(&f.text);
            let mut lines: Vec<usize> = find_word(&code, "unsafe")
                .into_iter()
                .map(|at| line_of(&code, at))
                .collect();
            lines.dedup();
            out.extend(
                lines
                    .into_iter()
                    .map(|l| format!("{}:{l}: `unsafe`", f.rel)),
            );
        }
        out
    }

    /// Empty if `src/lib.rs` has an inner `#![deny(..)]` naming `unsafe_code`.
    pub fn lib_denies_unsafe(root: &Path) -> Vec<String> {
        let path = root.join("src/lib.rs");
        let text = fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("tidy: cannot read {}: {e}", path.display()));
        let code: String = code_only(&text)
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        let denies = code.match_indices("#![deny(").any(|(at, m)| {
            let list = &code[at + m.len()..];
            let list = &list[..list.find(')').unwrap_or(list.len())];
            list.split(',').any(|lint| lint == "unsafe_code")
        });
        if denies {
            Vec::new()
        } else {
            vec!["src/lib.rs:1: no `#![deny(unsafe_code)]`".to_string()]
        }
    }

    /// Source files over `max` lines.
    pub fn long_files(root: &Path, max: usize) -> Vec<String> {
        source_files(root)
            .into_iter()
            .filter_map(|f| {
                let n = f.text.lines().count();
                (n > max).then(|| format!("{}: {n} lines (limit {max})", f.rel))
            })
            .collect()
    }

    /// Source files whose first non-empty line is not a `//!` line with text.
    pub fn missing_module_docs(root: &Path) -> Vec<String> {
        source_files(root)
            .into_iter()
            .filter_map(|f| {
                let first = f
                    .text
                    .lines()
                    .enumerate()
                    .find(|(_, l)| !l.trim().is_empty());
                match first {
                    Some((_, l)) if l.trim_start().starts_with("//!") && l.len() > 4 => None,
                    Some((i, l)) => Some(format!(
                        "{}:{}: does not start with a `//!` paragraph (first line: `{}`)",
                        f.rel,
                        i + 1,
                        l.trim()
                    )),
                    None => Some(format!("{}:1: empty file, no `//!` paragraph", f.rel)),
                }
            })
            .collect()
    }

    /// Lines with `process::exit` in code in any file but `src/main.rs`.
    pub fn process_exit_outside_main(root: &Path) -> Vec<String> {
        let mut out = Vec::new();
        for f in source_files(root) {
            if f.rel == "src/main.rs" {
                continue;
            }
            let code = code_only(&f.text);
            let mut lines: Vec<usize> = find_word(&code, "process::exit")
                .into_iter()
                .map(|at| line_of(&code, at))
                .collect();
            lines.dedup();
            out.extend(
                lines
                    .into_iter()
                    .map(|l| format!("{}:{l}: `process::exit`", f.rel)),
            );
        }
        out
    }

    /// The rules on trees made for them: a compliant tree passes every rule; each violating
    /// file trips its rule, at its line, and no other.
    mod self_test {
        use super::*;
        use crate::tidy::{MAX_LINES, UNSAFE_ALLOWED};

        const LIB: &str = "//! A crate.\n\n#![deny(unsafe_code)]\n\npub mod dsp;\npub mod fe;\n";

        /// Compliant files that come close to every rule without breaking one.
        fn compliant() -> Vec<(&'static str, String)> {
            vec![
                ("src/lib.rs", LIB.to_string()),
                (
                    "src/main.rs",
                    "//! The binary.\n\nfn main() {\n    std::process::exit(2);\n}\n".to_string(),
                ),
                (
                    "src/dsp/simd.rs",
                    "//! SIMD kernels.\n#![allow(unsafe_code)]\n\
                     pub unsafe fn k() {}\n"
                        .to_string(),
                ),
                (
                    "src/dsp/mod.rs",
                    "//! Pure signal processing: no std::fs, no mcap, no unsafe, no File::open.\n\
                     \n\
                     // Not std::io::Write, nor println!, nor crate::config, nor unsafe code.\n\
                     /* block: std::fs::read, tokio /* nested: mcap */ crate::ingest */\n\
                     use std::{collections::HashMap, fmt};\n\
                     pub struct MtxFile;\n\
                     impl MtxFile { pub fn new() -> Self { MtxFile } }\n\
                     pub fn f<'a>(x: &'a str) -> (&'a str, char, char, &'static str) {\n\
                     \x20   let _m: HashMap<u8, u8> = HashMap::new();\n\
                     \x20   let _ = MtxFile::new();\n\
                     \x20   let not_mcap_here = 1; let mcapx = not_mcap_here;\n\
                     \x20   let _ = (mcapx, unsafe_code_lint_name());\n\
                     \x20   (x, '\"', '\\'', r#\"std::fs \"unsafe\" process::exit\"#)\n\
                     }\n\
                     fn unsafe_code_lint_name() -> &'static str { \"unsafe std::io println!\" }\n\
                     \n\
                     #[cfg(test)]\n\
                     #[allow(clippy::all)]\n\
                     mod tests {\n\
                     \x20   use std::io::Write;\n\
                     \x20   #[test]\n\
                     \x20   fn t() { std::fs::write(\"x\", b\"\").ok(); println!(\"ok\"); }\n\
                     }\n"
                    .to_string(),
                ),
                (
                    "src/fe/mod.rs",
                    "//! The FE layer.\n\n#[cfg(test)]\nmod tests;\n\npub fn g() {}\n".to_string(),
                ),
                (
                    "src/fe/tests.rs",
                    "//! FE tests.\nuse std::fs;\nuse crate::config::X;\n".to_string(),
                ),
                (
                    "src/record.rs",
                    format!(
                        "//! Writer; may do I/O.\nuse std::fs;\n{}",
                        "// x\n".repeat(MAX_LINES - 2)
                    ),
                ),
            ]
        }

        fn build(files: &[(&str, String)]) -> tempfile::TempDir {
            let dir = tempfile::tempdir().unwrap();
            for (rel, text) in files {
                let path = dir.path().join(rel);
                fs::create_dir_all(path.parent().unwrap()).unwrap();
                fs::write(&path, text).unwrap();
            }
            dir
        }

        /// Every rule's violations on the tree, in rule order.
        fn all_rules(root: &Path) -> [Vec<String>; 6] {
            [
                pure_layers(root),
                unsafe_outside(root, UNSAFE_ALLOWED),
                lib_denies_unsafe(root),
                long_files(root, MAX_LINES),
                missing_module_docs(root),
                process_exit_outside_main(root),
            ]
        }

        /// The compliant tree with `changes` applied (a file replaced or added) gives exactly
        /// `expected` from rule number `rule` and nothing from the others.
        fn fires(changes: &[(&'static str, String)], rule: usize, expected: &[&str]) {
            let mut files = compliant();
            for (rel, text) in changes {
                files.retain(|(r, _)| r != rel);
                files.push((rel, text.clone()));
            }
            let dir = build(&files);
            let got = all_rules(dir.path());
            for (k, v) in got.iter().enumerate() {
                if k == rule {
                    assert_eq!(v, expected, "rule {k}");
                } else {
                    assert!(v.is_empty(), "rule {k} fired unexpectedly: {v:?}");
                }
            }
        }

        #[test]
        fn compliant_tree_passes_every_rule() {
            let dir = build(&compliant());
            for (k, v) in all_rules(dir.path()).iter().enumerate() {
                assert!(v.is_empty(), "rule {k}: {v:?}");
            }
        }

        #[test]
        fn pure_layer_io_and_imports_fire() {
            let bad = "//! Not so pure.\nuse std::io::{self, Write};\n\
                       use std::{fmt,\n    fs};\n\
                       use crate::config::Side;\n\
                       fn f() { let _ = std::fs::File::create(\"a\"); eprintln!(\"x\"); }\n\
                       fn g() { let _ = mcap::Writer; tokio::spawn(); crate::replay::go(); }\n\
                       fn h() { println!(\"{}\", 1) }\n\
                       #[cfg(test)]\nmod tests;\n\
                       fn after_declaration() { std::net::TcpStream::connect(\"a\"); }\n\
                       #[cfg(test)]\nmod tests_helpers {\n    use std::fs;\n}\n";
            fires(
                &[("src/fe/bad.rs", bad.to_string())],
                0,
                &[
                    "src/fe/bad.rs:2: `std::io`",
                    "src/fe/bad.rs:4: `std::{fs}`",
                    "src/fe/bad.rs:5: `crate::config`",
                    "src/fe/bad.rs:6: `File::`",
                    "src/fe/bad.rs:6: `eprintln!`",
                    "src/fe/bad.rs:6: `std::fs`",
                    "src/fe/bad.rs:7: `crate::replay`",
                    "src/fe/bad.rs:7: `mcap`",
                    "src/fe/bad.rs:7: `tokio`",
                    "src/fe/bad.rs:8: `println!`",
                    "src/fe/bad.rs:11: `std::net`",
                    "src/fe/bad.rs:14: `std::fs`",
                ],
            );
            // The same file outside the pure layers is nobody's business here.
            fires(&[("src/ingest/bad.rs", bad.to_string())], 0, &[]);
        }

        #[test]
        fn unsafe_outside_the_allowed_files_fires() {
            fires(
                &[(
                    "src/dsp/resample.rs",
                    "//! Resampling.\n// unsafe in a comment\nfn f() {\n    let _ = \"unsafe\";\n    \
                     unsafe { g() } // unsafe\n}\n#[cfg(test)]\nmod tests {\n    fn t() { unsafe { h() } }\n}\n"
                        .to_string(),
                )],
                1,
                &["src/dsp/resample.rs:5: `unsafe`", "src/dsp/resample.rs:9: `unsafe`"],
            );
        }

        #[test]
        fn missing_deny_unsafe_code_fires() {
            let expected = ["src/lib.rs:1: no `#![deny(unsafe_code)]`"];
            fires(
                &[("src/lib.rs", "//! A crate.\npub mod dsp;\n".to_string())],
                2,
                &expected,
            );
            let in_comment = "//! A crate.\n// #![deny(unsafe_code)]\n#![deny(missing_docs)]\n";
            fires(&[("src/lib.rs", in_comment.to_string())], 2, &expected);
            let listed = "//! A crate.\n#![deny(missing_docs, unsafe_code)]\n";
            fires(&[("src/lib.rs", listed.to_string())], 2, &[]);
        }

        #[test]
        fn a_file_over_the_limit_fires() {
            let long = format!("//! Long.\n{}", "// x\n".repeat(MAX_LINES));
            fires(
                &[("src/sim/long.rs", long)],
                3,
                &["src/sim/long.rs: 1001 lines (limit 1000)"],
            );
        }

        #[test]
        fn a_file_without_a_doc_paragraph_fires() {
            fires(
                &[
                    ("src/a.rs", "\n// A plain comment.\n//! Too late.\n".to_string()),
                    ("src/b/c.rs", "/// An item doc.\nfn f() {}\n".to_string()),
                    ("src/d.rs", String::new()),
                ],
                4,
                &[
                    "src/a.rs:2: does not start with a `//!` paragraph (first line: `// A plain comment.`)",
                    "src/b/c.rs:1: does not start with a `//!` paragraph (first line: `/// An item doc.`)",
                    "src/d.rs:1: empty file, no `//!` paragraph",
                ],
            );
        }

        #[test]
        fn process_exit_outside_main_fires() {
            fires(
                &[(
                    "src/pipeline.rs",
                    "//! Driver.\n// process::exit in a comment\nfn f() {\n    \
                     let _ = \"process::exit\";\n    std::process::exit(3);\n}\n"
                        .to_string(),
                )],
                5,
                &["src/pipeline.rs:5: `process::exit`"],
            );
        }
    }
}
