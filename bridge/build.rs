//! Links the bridge as the root package links its binaries (its build.rs):
//! every loadable segment aligned to 2 MiB, so that under `--rt` its code
//! is mapped on 2 MiB pages (`safeswarm_os::huge_text`) like theirs.

fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg-bins=-Wl,-z,max-page-size=0x200000,-z,separate-loadable-segments");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
