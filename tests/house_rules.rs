//! The house rules of the source tree (issue 29), checked by reading it:
//! a crate whose `src/` has no `unsafe` forbids it at every crate root
//! (`#![forbid(unsafe_code)]`), so none slips in unreviewed; a crate that
//! has some denies `clippy::undocumented_unsafe_blocks`, so every block says
//! why it is sound; and no function outside test code is over
//! [`MAX_FN_LINES`] lines. The scanner is in `tests/house/`.

mod house;

use std::path::Path;

use house::{Package, long_functions, packages};

/// The longest a function may be outside test code [lines, header to
/// closing brace].
const MAX_FN_LINES: usize = 60;

/// Functions allowed over [`MAX_FN_LINES`], as `path:name` (none).
const KNOWN_LONG: &[&str] = &[];

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn a_crate_without_unsafe_forbids_it_at_every_root() {
    let missing: Vec<String> = packages(root())
        .iter()
        .filter(|p| !p.has_unsafe())
        .flat_map(|p: &Package| p.roots().into_iter().filter(|r| !house::forbids_unsafe(r)))
        .map(|r| r.strip_prefix(root()).unwrap_or(&r).display().to_string())
        .collect();
    assert!(
        missing.is_empty(),
        "no unsafe in these crates, but no #![forbid(unsafe_code)] at their roots: {missing:?}"
    );
}

#[test]
fn a_crate_with_unsafe_denies_undocumented_unsafe_blocks() {
    let missing: Vec<String> = packages(root())
        .iter()
        .filter(|p| p.has_unsafe() && !p.denies_undocumented_unsafe())
        .map(|p| p.dir.strip_prefix(root()).unwrap_or(&p.dir).display().to_string())
        .collect();
    assert!(missing.is_empty(), "unsafe without clippy::undocumented_unsafe_blocks = deny: {missing:?}");
}

#[test]
fn no_function_outside_tests_is_over_the_limit() {
    let long: Vec<String> = long_functions(root(), MAX_FN_LINES)
        .into_iter()
        .filter(|f| !KNOWN_LONG.contains(&format!("{}:{}", f.path, f.name).as_str()))
        .map(|f| format!("{} lines: {}:{} {}", f.lines, f.path, f.line, f.name))
        .collect();
    assert!(long.is_empty(), "functions over {MAX_FN_LINES} lines (split them):\n{}", long.join("\n"));
}

#[test]
fn the_scanner_sees_unsafe_code_and_not_words() {
    let code = "fn f() { let unsafe_run = 1; // unsafe { x }\n let s = \"unsafe {\"; let c = '\"'; }";
    assert!(!house::code_has_unsafe(code), "identifiers, comments, strings and chars are not unsafe code");
    assert!(!house::code_has_unsafe("/* unsafe { } */ let r = r#\"unsafe fn\"#; fn g<'a>(x: &'a u8) {}"));
    assert!(house::code_has_unsafe("fn f() { let x = unsafe { g() }; }"));
    assert!(house::code_has_unsafe("unsafe impl Send for M {}"));
    assert!(house::code_has_unsafe("#[unsafe(no_mangle)] extern \"C\" fn f() {}"));
}

#[test]
fn the_scanner_measures_functions_and_skips_test_modules() {
    let body = "    let x = 1;\n".repeat(61);
    let text = format!(
        "pub(crate) fn long() {{\n{body}}}\nfn short() {{ \"}}\"; }}\ntrait T {{ fn decl(&self); }}\n#[cfg(test)]\nmod tests {{\n    fn in_test() {{\n{body}    }}\n}}\n"
    );
    let found = house::long_in_text("x.rs", &text, MAX_FN_LINES);
    let names: Vec<(&str, usize)> = found.iter().map(|f| (f.name.as_str(), f.lines)).collect();
    assert_eq!(names, [("long", 63)]);
}
