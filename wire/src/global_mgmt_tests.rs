//! Tests of the management segment against iceoryx2 itself: if its name,
//! layout or version assumption breaks, these fail.

use std::os::unix::fs::{MetadataExt, PermissionsExt};

use iceoryx2::prelude::NodeName;
use iceoryx2_bb_elementary::package_version::PackageVersion;

use super::*;
use crate::naming::{NodeError, RunName, create_node, remove_namespace};

/// A run of its own per test, with nothing left of an earlier one; its
/// files are removed when dropped, on every exit path.
struct Fresh(RunName);

impl Drop for Fresh {
    fn drop(&mut self) {
        remove_namespace(&self.0);
    }
}

fn fresh(tag: &str) -> (Fresh, RunName, Config) {
    let run = RunName::new(&format!("gm{tag}{}", std::process::id())).expect("a valid name");
    remove_namespace(&run);
    let config = run.config().expect("a config");
    std::fs::create_dir_all(run.root_dir().expect("a root")).expect("the run's directory");
    (Fresh(run.clone()), run, config)
}

fn node_name() -> NodeName {
    "t".try_into().expect("a node name")
}

/// The version word and the node counter ([`Storage`]'s `Data<MgmtState>`).
fn words(path: &Path) -> (u64, u32) {
    let b = std::fs::read(path).expect("the segment is readable");
    let version = u64::from_ne_bytes(b[0..8].try_into().expect("8 bytes"));
    let counter = u32::from_ne_bytes(b[8..12].try_into().expect("4 bytes"));
    (version, counter)
}

/// The run's `.global_mgmt` files.
fn segments(run: &RunName) -> Vec<PathBuf> {
    crate::naming::namespace_files(run)
        .0
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".global_mgmt"))
        .collect()
}

#[test]
fn the_segment_path_is_the_one_iceoryx2_creates() {
    let (_guard, run, config) = fresh("p");
    let node = iceoryx2::node::NodeBuilder::new()
        .config(&config)
        .create::<iceoryx2::prelude::ipc::Service>()
        .expect("iceoryx2 creates a node");
    let made = segments(&run);
    drop(node);
    assert_eq!(made, vec![segment_path(&config)], "iceoryx2 named its segment differently");
}

#[test]
fn iceoryx2_opens_the_secured_segment_and_counts_in_it() {
    let (_guard, run, config) = fresh("o");
    let pinned = secure(&config).expect("secured");
    let before = std::fs::metadata(pinned.path()).expect("it exists");
    assert_eq!(before.mode() & 0o777, 0o600);
    assert_eq!(words(pinned.path()), (PackageVersion::get().to_u64(), 0));
    let node = create_node(&run, &config, &node_name()).expect("a node");
    let after = std::fs::metadata(pinned.path()).expect("it still exists");
    let counted = words(pinned.path());
    let all = segments(&run);
    drop(node);
    assert_eq!((after.dev(), after.ino()), (before.dev(), before.ino()), "iceoryx2 replaced the segment");
    assert_eq!(after.mode() & 0o777, 0o600);
    assert_eq!(counted, (PackageVersion::get().to_u64(), 1), "iceoryx2 did not count the node in it");
    assert_eq!(all, vec![pinned.path().to_owned()]);
}

#[test]
fn an_exposed_segment_is_replaced_by_an_owner_only_one() {
    let (_guard, run, config) = fresh("x");
    let path = secure(&config).expect("secured").path().to_owned();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o666)).expect("chmod");
    let exposed = std::fs::metadata(&path).expect("it exists").ino();
    let pinned = secure(&config).expect("secured again");
    let m = std::fs::metadata(pinned.path()).expect("it exists");
    let node = create_node(&run, &config, &node_name());
    assert_ne!(m.ino(), exposed, "the exposed inode was kept");
    assert_eq!(m.mode() & 0o777, 0o600);
    assert!(node.is_ok(), "{:?}", node.err());
}

#[test]
fn a_segment_of_another_user_is_refused() {
    if user_root::uid() != 0 {
        eprintln!("skipped: giving a file to another user needs root");
        return;
    }
    let (_guard, run, config) = fresh("f");
    let path = secure(&config).expect("secured").path().to_owned();
    std::os::unix::fs::chown(&path, Some(65534), Some(65534)).expect("chown");
    let err = create_node(&run, &config, &node_name()).err();
    assert!(matches!(err, Some(NodeError::Foreign { owner: 65534, .. })), "{err:?}");
}
