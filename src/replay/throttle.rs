//! Lines said on stderr by kind: the first few of each kind are printed, the rest counted and
//! summarised once at the end, so a bag damaged in every message does not flood the terminal.
//! A line's kind is its text with every run of digits taken for one number (the same
//! complaint at another offset, time or count is the same kind). Pure: the caller prints.

use std::collections::HashMap;

/// Lines of one kind printed before the rest are only counted.
pub const FIRST_OF_A_KIND: usize = 5;

#[derive(Debug, Default)]
struct Kind {
    seen: usize,
    first: String,
}

/// Decides which lines are printed, and what is said of the others at the end.
#[derive(Debug)]
pub struct Throttle {
    first: usize,
    kinds: HashMap<String, Kind>,
    /// Kinds in the order they were first seen, for a stable summary.
    order: Vec<String>,
}

impl Throttle {
    /// Prints the first `first` lines of each kind.
    pub fn new(first: usize) -> Throttle {
        Throttle {
            first,
            kinds: HashMap::new(),
            order: Vec::new(),
        }
    }

    /// The line to print for `line`: itself while its kind has been seen fewer than `first`
    /// times, a note after the last of them, then nothing.
    pub fn admit(&mut self, line: &str) -> Option<String> {
        let key = kind_of(line);
        let k = self.kinds.entry(key.clone()).or_default();
        if k.seen == 0 {
            k.first = line.to_string();
            self.order.push(key);
        }
        k.seen += 1;
        match k.seen.cmp(&self.first) {
            std::cmp::Ordering::Less => Some(line.to_string()),
            std::cmp::Ordering::Equal => Some(format!(
                "{line}\n(further lines like this one are counted, not printed)"
            )),
            std::cmp::Ordering::Greater => None,
        }
    }

    /// One line per kind of which lines went unprinted: how many, and the first of them.
    pub fn summary(&self) -> Vec<String> {
        self.order
            .iter()
            .filter_map(|key| {
                let k = &self.kinds[key];
                (k.seen > self.first)
                    .then(|| format!("{} more line(s) like: {}", k.seen - self.first, k.first))
            })
            .collect()
    }
}

/// The text with each run of ASCII digits replaced by `#`.
fn kind_of(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut in_number = false;
    for c in line.chars() {
        if c.is_ascii_digit() {
            if !in_number {
                out.push('#');
            }
            in_number = true;
        } else {
            out.push(c);
            in_number = false;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_few_of_a_kind_printed_the_rest_counted() {
        let mut t = Throttle::new(2);
        let chunk = |o: u32| format!("error: a.mcap: chunk at offset {o}: bad CRC");
        assert_eq!(t.admit(&chunk(10)), Some(chunk(10)));
        assert_eq!(
            t.admit("warning: sensor ab-1 silent"),
            Some("warning: sensor ab-1 silent".into())
        );
        let second = t.admit(&chunk(2000)).unwrap();
        assert!(second.starts_with(&chunk(2000)) && second.contains("counted, not printed"));
        for o in 0..100 {
            assert_eq!(t.admit(&chunk(30_000 + o)), None);
        }
        // Another kind is not held back by the first one.
        assert!(t.admit("error: a.mcap: missing footer").is_some());
        assert_eq!(
            t.summary(),
            vec![format!("100 more line(s) like: {}", chunk(10))]
        );
    }

    #[test]
    fn kinds_differ_by_their_words_not_their_numbers() {
        assert_eq!(
            kind_of("offset 12 at 1.5 s"),
            kind_of("offset 999 at 20.25 s")
        );
        assert_ne!(
            kind_of("offset 12: bad CRC"),
            kind_of("offset 12: bad zstd frame")
        );
    }
}
