//! The math of safeswarm, pure: no IPC, no clock, no I/O.
//!
//! Everything here follows Wang, Dong, Hong & Johansson, *Distributed
//! safety-critical control of nonlinear multi-agent systems* (Automatica), with
//! equation numbers in the docs, and docs/design.md where the paper is silent.
//! The agent (which enforces safety), the world (which integrates) and the
//! monitor (which verifies it) all call these functions, so the math exists once.
//!
//! Positions live in R^n with n = 2 or 3. Internally every vector is a
//! [`Vec3`]; a planar system keeps its third component exactly zero, which all
//! models and constraints here preserve (their z-components vanish when the
//! inputs' do), so one code path serves both dimensions with no rounding
//! difference.
#![forbid(unsafe_code)]

pub mod age;
pub mod assumption;
pub mod barrier;
pub mod certificate;
pub mod constraint;
pub mod dynamics;
pub mod escape;
pub mod factor;
pub mod filter;
pub mod guard;
pub mod hold;
pub mod integrate;
pub mod math;
pub mod neighbors;
pub mod nominal;
pub mod obstacle;
pub mod params;
pub mod perception;
pub mod safety;
pub mod sampled;
pub mod saturation;
pub mod system;
pub mod truncation;

pub use math::{AgentState, Mat3, Vec3};
pub use params::BarrierParams;
pub use perception::{LeaderSignal, Neighbor, Perception, Scene, perceive};
pub use system::{AgentSpec, ControlOutput, System};
