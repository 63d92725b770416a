//! Edits of a valid text file (a scenario's TOML, STATE.json, a recording's
//! CSV or its sidecar): drop or duplicate a line, put another token in place
//! of a number, misspell a key (or the first word of a line), cut the file
//! short. Each edit's `Index` is scaled to the text at hand.

use proptest::prelude::*;
use proptest::sample::{Index, select};

/// What may stand in for a number: non-finite, negative, huge, out of
/// range, empty and the wrong type, in TOML's, JSON's and CSV's spellings.
pub const REPLACEMENTS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "+inf",
    "Infinity",
    "-Infinity",
    "-1",
    "-1.5",
    "0",
    "-0.0",
    "",
    "1e-320",
    "1e308",
    "1e400",
    "1e999",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "4294967296",
    "true",
    "\"x\"",
    "[]",
    "{}",
    "null",
    "[1.0]",
    "[1.0, 2.0, 3.0]",
];

/// One edit.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Leave a line out.
    DropLine(Index),
    /// Write a line twice.
    DuplicateLine(Index),
    /// Replace the n-th number-like token of the file.
    Number(Index, String),
    /// Misspell the key (or first word) of a line.
    RenameKey(Index, String),
    /// Cut the file there.
    Truncate(Index),
}

/// How a kind of file is edited.
#[derive(Debug, Clone, Copy)]
pub struct Text {
    /// The letters a misspelt key is made of.
    pub key_chars: &'static [char],
    /// What may stand in for a number (non-finite, negative, huge, the wrong type).
    pub replacements: &'static [&'static str],
    /// Small integers put in place of a number are below this.
    pub small: u32,
    /// Keys are quoted (JSON): a misspelt key keeps its quote, leading
    /// spaces and quotes dropped.
    pub quoted: bool,
}

impl Text {
    fn number(self) -> impl Strategy<Value = String> {
        prop_oneof![
            select(self.replacements).prop_map(str::to_owned),
            any::<f64>().prop_map(|x| format!("{x:?}")),
            any::<i64>().prop_map(|x| x.to_string()),
            (0..self.small).prop_map(|x| x.to_string()),
        ]
    }

    /// Any one edit, numbers weighted `number_weight` to 1 for each other kind.
    pub fn edit(self, number_weight: u32) -> impl Strategy<Value = Edit> {
        let key =
            proptest::collection::vec(select(self.key_chars), 1..6).prop_map(|c| c.into_iter().collect::<String>());
        prop_oneof![
            1 => any::<Index>().prop_map(Edit::DropLine),
            1 => any::<Index>().prop_map(Edit::DuplicateLine),
            number_weight => (any::<Index>(), self.number()).prop_map(|(i, n)| Edit::Number(i, n)),
            1 => (any::<Index>(), key).prop_map(|(i, k)| Edit::RenameKey(i, k)),
            1 => any::<Index>().prop_map(Edit::Truncate),
        ]
    }

    /// `text` with `e` applied.
    #[must_use]
    pub fn apply(self, text: &str, e: &Edit) -> String {
        let lines: Vec<&str> = text.split_inclusive('\n').collect();
        let line = |i: &Index| i.index(lines.len().max(1));
        match e {
            Edit::DropLine(i) if !lines.is_empty() => with_line(&lines, line(i), &[]),
            Edit::DuplicateLine(i) if !lines.is_empty() => {
                let k = line(i);
                with_line(&lines, k, &[lines[k], lines[k]])
            }
            Edit::Number(i, n) => match numbers(text) {
                spans if spans.is_empty() => text.to_owned(),
                spans => {
                    let (a, b) = spans[i.index(spans.len())];
                    format!("{}{n}{}", &text[..a], &text[b..])
                }
            },
            Edit::RenameKey(i, key) if !lines.is_empty() => {
                let k = line(i);
                let l = if self.quoted { lines[k].trim_start_matches([' ', '"']) } else { lines[k] };
                let word = l.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(l.len());
                let quote = if self.quoted { "\"" } else { "" };
                let renamed = format!("{quote}{key}{}", &l[word..]);
                with_line(&lines, k, &[renamed.as_str()])
            }
            Edit::Truncate(i) => {
                let mut cut = i.index(text.len() + 1);
                while !text.is_char_boundary(cut) {
                    cut -= 1;
                }
                text[..cut].to_owned()
            }
            _ => text.to_owned(),
        }
    }
}

fn with_line(lines: &[&str], k: usize, new: &[&str]) -> String {
    lines.iter().enumerate().flat_map(|(j, l)| if j == k { new.to_vec() } else { vec![*l] }).collect()
}

/// The byte ranges of number-like tokens: an optional `-`, a digit, then
/// digits, letters, `.`, `_`, exponents and signs.
#[must_use]
pub fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut end = i;
            while end < b.len() && (b[end].is_ascii_alphanumeric() || b"._+-".contains(&b[end])) {
                end += 1;
            }
            spans.push((start, end));
            i = end;
        } else {
            i += 1;
        }
    }
    spans
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_found_with_their_sign_and_exponent() {
        let t = "a = -1.5e3\nb = [2, x7]\n";
        let got: Vec<&str> = numbers(t).iter().map(|&(a, b)| &t[a..b]).collect();
        assert_eq!(got, ["-1.5e3", "2", "7"]);
    }
}
