//! Links the binaries so that their code can be mapped on 2 MiB pages
//! (`safeswarm_os::huge_text`): every loadable segment aligned to 2 MiB,
//! so a segment's addresses and file offsets agree modulo 2 MiB.

fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg-bins=-Wl,-z,max-page-size=0x200000,-z,separate-loadable-segments");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
