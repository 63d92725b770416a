//! Rust source with its comments, strings and character literals blanked
//! (newlines kept, so line numbers still hold), enough to find keywords and
//! count braces without a parser.

/// `text` with every comment, string and char literal replaced by spaces
/// (their newlines kept), so that `"}"` counts no brace.
pub fn blank(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < c.len() {
        let end = literal_or_comment_end(&c, i);
        if end == i {
            out.push(c[i]);
            i += 1;
        } else {
            out.extend(c[i..end].iter().map(|&ch| if ch == '\n' { '\n' } else { ' ' }));
            i = end;
        }
    }
    out
}

/// Where the comment or literal starting at `i` ends (`i` when none starts
/// there).
fn literal_or_comment_end(c: &[char], i: usize) -> usize {
    let at = |k: usize| c.get(k).copied().unwrap_or('\0');
    let ident_before = i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_');
    match (at(i), at(i + 1)) {
        ('/', '/') => c[i..].iter().position(|&x| x == '\n').map_or(c.len(), |p| i + p),
        ('/', '*') => block_comment_end(c, i),
        ('"', _) => string_end(c, i + 1),
        ('r' | 'b', _) if !ident_before => raw_or_byte_end(c, i),
        ('\'', '\\') => c[i + 2..].iter().position(|&x| x == '\'').map_or(c.len(), |p| i + 3 + p),
        ('\'', _) if at(i + 2) == '\'' => i + 3,
        _ => i,
    }
}

/// The end of a (nested) block comment starting at `i`.
fn block_comment_end(c: &[char], i: usize) -> usize {
    let (mut depth, mut k) = (0usize, i);
    while k + 1 < c.len() {
        match (c[k], c[k + 1]) {
            ('/', '*') => (depth, k) = (depth + 1, k + 2),
            ('*', '/') => {
                (depth, k) = (depth - 1, k + 2);
                if depth == 0 {
                    return k;
                }
            }
            _ => k += 1,
        }
    }
    c.len()
}

/// The end of a string whose contents start at `k` (after its `"`).
fn string_end(c: &[char], mut k: usize) -> usize {
    while k < c.len() {
        match c[k] {
            '\\' => k += 2,
            '"' => return k + 1,
            _ => k += 1,
        }
    }
    c.len()
}

/// The end of `r"…"`, `r#"…"#`, `b"…"`, `br#"…"#` or `b'…'` at `i`; `i`
/// when the letter starts an identifier instead.
fn raw_or_byte_end(c: &[char], i: usize) -> usize {
    let mut k = i + usize::from(c[i] == 'b');
    match c.get(k) {
        Some('\'') if c[i] == 'b' => return literal_or_comment_end(c, k).max(k + 1),
        Some('"') if c[i] == 'b' => return string_end(c, k + 1),
        Some('r') => k += 1,
        _ => return i,
    }
    let hashes = c[k..].iter().take_while(|&&x| x == '#').count();
    if c.get(k + hashes) != Some(&'"') {
        return i;
    }
    let close: Vec<char> = std::iter::once('"').chain(std::iter::repeat_n('#', hashes)).collect();
    let body = k + hashes + 1;
    c[body..].windows(close.len()).position(|w| w == close.as_slice()).map_or(c.len(), |p| body + p + close.len())
}

/// Whether blanked code uses the keyword `unsafe` (a block, fn, impl,
/// trait, extern block or `#[unsafe(...)]` attribute).
pub fn has_unsafe_keyword(blanked: &str) -> bool {
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    blanked.match_indices("unsafe").any(|(at, w)| {
        let before = blanked[..at].chars().next_back();
        let after = blanked[at + w.len()..].chars().next();
        !before.is_some_and(|b| ident(b) || b == '#') && !after.is_some_and(ident)
    })
}
