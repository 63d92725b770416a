//! Edits of a valid text file (the CSV, the sidecar JSON): drop, duplicate
//! or truncate a line (in the pretty-printed sidecar: drop or duplicate a
//! key), put nan/inf/negative/huge or a wrong type in place of a number,
//! misspell a key, cut the file short.

use proptest::prelude::*;
use proptest::sample::{Index, select};

/// What may stand in for a number: non-finite, negative, huge, out of range,
/// and the wrong type, in CSV's and JSON's spellings.
const REPLACEMENTS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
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

/// One edit of a valid file; each `Index` is scaled to the text at hand.
#[derive(Debug, Clone)]
pub enum Edit {
    DropLine(Index),
    DuplicateLine(Index),
    /// Replace the n-th number-like token of the file.
    Number(Index, String),
    /// Misspell the key (or first word) of a line.
    RenameKey(Index, String),
    Truncate(Index),
}

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        select(REPLACEMENTS).prop_map(str::to_owned),
        any::<f64>().prop_map(|x| format!("{x:?}")),
        any::<i64>().prop_map(|x| x.to_string()),
        (0u32..300).prop_map(|x| x.to_string()),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    let key = proptest::collection::vec(select(&['a', 'k', 't', '0', '_', '"', 'x'][..]), 1..6)
        .prop_map(|c| c.into_iter().collect::<String>());
    prop_oneof![
        1 => any::<Index>().prop_map(Edit::DropLine),
        1 => any::<Index>().prop_map(Edit::DuplicateLine),
        4 => (any::<Index>(), number()).prop_map(|(i, n)| Edit::Number(i, n)),
        1 => (any::<Index>(), key).prop_map(|(i, k)| Edit::RenameKey(i, k)),
        1 => any::<Index>().prop_map(Edit::Truncate),
    ]
}

/// The byte ranges of number-like tokens: an optional `-`, a digit, then
/// digits, `.`, exponents and signs.
fn numbers(text: &str) -> Vec<(usize, usize)> {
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

fn with_line(lines: &[&str], k: usize, new: &[&str]) -> String {
    lines.iter().enumerate().flat_map(|(j, l)| if j == k { new.to_vec() } else { vec![*l] }).collect()
}

fn apply(text: &str, e: &Edit) -> String {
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
            let l = lines[k].trim_start_matches([' ', '"']);
            let word = l.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(l.len());
            let renamed = format!("\"{key}{}", &l[word..]);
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

/// One to four edits of `base`.
pub fn edited(base: String) -> impl Strategy<Value = String> {
    proptest::collection::vec(edit(), 1..5).prop_map(move |es| es.iter().fold(base.clone(), |t, e| apply(&t, e)))
}
