//! A run's processes on one host, shared by the world and the bridge: the
//! children a world or bridge spawns (with their keys handed over a socket),
//! a run's iceoryx2 namespace (created, owned, removed), and fixed-memory
//! latency statistics.

pub mod children;
pub mod latency;
pub mod namespace;

pub use children::{Children, flag, rt_args};
pub use latency::Latency;
pub use namespace::{Namespace, NamespaceError};
