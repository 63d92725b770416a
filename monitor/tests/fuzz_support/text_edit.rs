//! Edits of a valid text file (the CSV, the sidecar JSON): drop, duplicate
//! or truncate a line (in the pretty-printed sidecar: drop or duplicate a
//! key), put nan/inf/negative/huge or a wrong type in place of a number,
//! misspell a key, cut the file short.

use proptest::prelude::*;
use safeswarm_fuzzing::text::{REPLACEMENTS, Text};

/// How the CSV and the sidecar JSON are edited.
const TEXT: Text =
    Text { key_chars: &['a', 'k', 't', '0', '_', '"', 'x'], replacements: REPLACEMENTS, small: 300, quoted: true };

/// One to four edits of `base`.
pub fn edited(base: String) -> impl Strategy<Value = String> {
    proptest::collection::vec(TEXT.edit(4), 1..5)
        .prop_map(move |es| es.iter().fold(base.clone(), |t, e| TEXT.apply(&t, e)))
}
