//! The raw TOML schema, exactly as written in a scenario file. Every table
//! denies unknown fields; defaults are named where they apply. Agent and
//! obstacle numbers are 0-based everywhere (the paper's agent k is index k−1).

use serde::de::{self, DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer};

/// A whole scenario file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name; scopes the default run name. Default: the file stem.
    pub name: Option<String>,
    /// Free text for readers.
    pub description: Option<String>,
    /// Position dimension n: 2 or 3.
    pub dim: usize,
    /// Time settings.
    pub simulation: SimulationFile,
    /// Barrier and safety-controller parameters.
    pub barrier: BarrierFile,
    /// Model, constraint and nominal controller of every agent unless the
    /// agent overrides them.
    pub defaults: DefaultsFile,
    /// Generated agents (circle or random placement); exclusive with `agents`.
    pub placement: Option<PlacementFile>,
    /// Explicit agents.
    #[serde(default)]
    pub agents: Vec<AgentFile>,
    /// Obstacles, indexed after the agents.
    #[serde(default)]
    pub obstacles: Vec<ObstacleFile>,
    /// Connectivity preservation (45).
    pub connectivity: Option<ConnectivityFile>,
    /// Virtual leader (44).
    pub leader: Option<LeaderFile>,
    /// `[safety]`: which δ the agents apply (default: the paper's).
    pub safety: Option<SafetyFile>,
}

/// `[safety]` (docs/design.md §15).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyFile {
    /// "guarded" (docs/design.md §21, the default), "paper" (δ of (21))
    /// or "sampled" (docs/design.md §15).
    #[serde(default)]
    pub mode: SafetyModeFile,
    /// The guarded mode's braking deceleration a [m/s²] (docs/design.md
    /// §21); default 5, and never above an agent's u_max (capped there).
    pub brake_accel: Option<f64>,
    /// "none" (the default) or "right-hand" (docs/design.md §16).
    #[serde(default)]
    pub escape: EscapeFile,
    /// Every agent's actuator bound ‖u_i‖ ≤ u_max [m/s²] unless the agent
    /// gives its own (docs/design.md §17); default none (unbounded).
    pub u_max: Option<f64>,
}

/// `[safety] escape`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EscapeFile {
    /// No escape (the paper's controller).
    #[default]
    None,
    /// Turn û to the right while stalled.
    RightHand,
}

impl EscapeFile {
    /// The control crate's escape.
    #[must_use]
    pub fn escape(self) -> safeswarm_control::escape::Escape {
        match self {
            Self::None => safeswarm_control::escape::Escape::None,
            Self::RightHand => safeswarm_control::escape::Escape::RightHand,
        }
    }
}

/// `[safety] mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SafetyModeFile {
    /// The braking guard (docs/design.md §21): the default.
    #[default]
    Guarded,
    /// The paper's δ (21).
    Paper,
    /// The sampled-time δ.
    Sampled,
}

impl SafetyModeFile {
    /// The control crate's mode.
    #[must_use]
    pub fn mode(self) -> safeswarm_control::sampled::SafetyMode {
        match self {
            Self::Paper => safeswarm_control::sampled::SafetyMode::Paper,
            Self::Sampled => safeswarm_control::sampled::SafetyMode::Sampled,
            Self::Guarded => safeswarm_control::sampled::SafetyMode::Guarded,
        }
    }
}

/// `[simulation]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationFile {
    /// Duration [s].
    pub duration: f64,
    /// Tick length [s] (default 0.001).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// A control norm above this is a runaway: the run stops and reports it
    /// (default 1e6).
    #[serde(default = "default_runaway")]
    pub runaway_control_norm: f64,
    /// What the world applies for an agent whose process died, hung or sent
    /// invalid data (default "takeover").
    #[serde(default)]
    pub fault_fallback: Fallback,
    /// Gain k of the braking nominal û = −k q of the "safe" and "brake"
    /// fallbacks [1/s] (default 2).
    #[serde(default = "default_brake_gain")]
    pub brake_gain: f64,
}

/// The world's fallback for a faulty agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fallback {
    /// The world computes the agent's own control u = û + δ (5) from the
    /// truth, with its own nominal and δ (21) from its sensing view within
    /// R: the run goes on as if the agent had not failed.
    #[default]
    Takeover,
    /// The paper's safety controller over a braking nominal, computed by
    /// the world from the truth: u = û + δ (5) with û = −k q and δ (21)
    /// from the agent's sensing view within R. It brings the agent to rest
    /// and keeps its share of every barrier (but an agent parked where the
    /// others must pass can jam their controllers).
    Safe,
    /// Apply u = −k q blindly: decelerate to rest, ignoring every barrier.
    Brake,
    /// Keep applying its last valid command.
    Hold,
    /// Stop the whole run (exit 4).
    Stop,
}

fn default_brake_gain() -> f64 {
    2.0
}

fn default_dt() -> f64 {
    0.001
}
fn default_runaway() -> f64 {
    1e6
}

/// `[barrier]`: the parameters of (15)–(22) and (45).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BarrierFile {
    /// Sensing range R [m].
    #[serde(rename = "R")]
    pub sensing_range: f64,
    /// Minimum collision distance r [m].
    pub r: f64,
    /// r0 of (19a) [m], r < r0 < R.
    pub r0: f64,
    /// ε of (17).
    pub eps: f64,
    /// ε1 of (15), (18).
    pub eps1: f64,
    /// α of α_z¹(τ) = ατ.
    pub alpha: f64,
    /// γ of (21).
    pub gamma: f64,
    /// κ of (16), (22b) [1/s].
    pub kappa: f64,
    /// r1 of (45) [m], r < r1 < R; required with `[connectivity]`.
    pub r1: Option<f64>,
}

/// `[defaults]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DefaultsFile {
    /// Dynamics model.
    pub dynamics: DynamicsFile,
    /// Individual constraint.
    pub constraint: ConstraintFile,
    /// Nominal controller.
    pub nominal: NominalFile,
}

/// A dynamics model, tagged by `model`.
#[derive(Debug, Clone)]
pub enum DynamicsFile {
    /// (41).
    DoubleIntegrator,
    /// f̂ = −c_d‖q‖q, ĝ = g0/(1 + β‖q‖²) I.
    QuadraticDrag(QuadraticDragFile),
    /// Any other name: a kind the program registered (see
    /// [`crate::registry`]), with its other fields.
    Registered(String, toml::Table),
}

/// The fields of `model = "quadratic_drag"`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadraticDragFile {
    /// c_d [1/m].
    pub drag: f64,
    /// g0.
    pub gain: f64,
    /// β [s²/m²].
    pub gain_fade: f64,
}

/// An individual constraint, tagged by `kind`.
#[derive(Debug, Clone)]
pub enum ConstraintFile {
    /// c = −2pᵀq + (ρ² − pᵀp), (42)/(45).
    Disc(DiscFile),
    /// c = (w − n̂ᵀp) − n̂ᵀq.
    HalfPlane(HalfPlaneFile),
    /// No constraint.
    None,
}

/// The fields of `kind = "disc"`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscFile {
    /// ρ [m].
    pub radius: f64,
}

/// The fields of `kind = "half_plane"`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HalfPlaneFile {
    /// Outward normal (normalised on load).
    pub normal: Vec<f64>,
    /// w [m].
    pub offset: f64,
}

/// A nominal controller, tagged by `kind`.
#[derive(Debug, Clone)]
pub enum NominalFile {
    /// (43); each agent needs `swap_with` or `target`.
    Swap(SwapFile),
    /// (46).
    Flocking(FlockingFile),
    /// Formation towards the agents' `offset`s.
    Formation(FormationFile),
    /// Position consensus: formation with zero offsets.
    Consensus(FormationFile),
    /// Any other name: a kind the program registered (see
    /// [`crate::registry`]), with its other fields.
    Registered(String, toml::Table),
}

/// The fields of `kind = "swap"`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwapFile {
    /// k1.
    pub k1: f64,
    /// k2.
    pub k2: f64,
}

/// The fields of `kind = "flocking"`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlockingFile {
    /// Consensus gain (paper: 2).
    pub consensus_gain: f64,
    /// Leader gain (paper: 2).
    pub leader_gain: f64,
}

/// The fields of `kind = "formation"` and `kind = "consensus"`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationFile {
    /// k_p.
    pub kp: f64,
    /// k_v.
    pub kv: f64,
    /// k_d.
    pub kd: f64,
}

/// `[placement]`: generated agents, at rest, tagged by `kind`.
#[derive(Debug, Clone)]
pub enum PlacementFile {
    /// Evenly on a circle.
    Circle(CircleFile),
    /// Uniformly at random in a box.
    Random(RandomFile),
}

/// The fields of `kind = "circle"`: agent k at angle `angle_offset +
/// 2πk/count`, each swapping with its antipode (count even).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleFile {
    /// Number of agents.
    pub count: usize,
    /// Radius [m].
    pub radius: f64,
    /// Angle of agent 0 [rad] (default 0).
    #[serde(default)]
    pub angle_offset: f64,
}

/// The fields of `kind = "random"`: uniformly at random in the box |p_k| ≤
/// `extent`, at least `min_spacing` from each other and from obstacles, each
/// swapping through the origin (target −p(0)).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomFile {
    /// Number of agents.
    pub count: usize,
    /// Seed of the generator.
    pub seed: u64,
    /// Half-width of the box [m].
    pub extent: f64,
    /// Minimum spacing [m] (default r0: every pair starts in the internal set).
    pub min_spacing: Option<f64>,
}

/// One `[[agents]]` entry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentFile {
    /// Initial position [m].
    pub p: Vec<f64>,
    /// Initial velocity [m/s] (default 0).
    pub q: Option<Vec<f64>>,
    /// Swap partner (0-based): target is its initial position.
    pub swap_with: Option<usize>,
    /// Explicit swap target [m].
    pub target: Option<Vec<f64>>,
    /// Informed of the leader (a_i0 = 1).
    #[serde(default)]
    pub informed: bool,
    /// Formation offset [m].
    pub offset: Option<Vec<f64>>,
    /// Overrides `defaults.dynamics`.
    pub dynamics: Option<DynamicsFile>,
    /// Overrides `defaults.constraint`.
    pub constraint: Option<ConstraintFile>,
    /// Overrides `defaults.nominal`.
    pub nominal: Option<NominalFile>,
    /// The program run as this agent instead of the world's own (relative:
    /// to the scenario file's folder); see [`crate::program`].
    pub agent_bin: Option<std::path::PathBuf>,
    /// This agent's actuator bound [m/s²], overriding `safety.u_max`.
    pub u_max: Option<f64>,
}

/// One `[[obstacles]]` entry: give `p` (static), `p` and `velocity`, or
/// `waypoints` and `speed`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleFile {
    /// Position [m] (at t = 0 when moving at constant velocity).
    pub p: Option<Vec<f64>>,
    /// Constant velocity [m/s].
    pub velocity: Option<Vec<f64>>,
    /// Waypoint path [m].
    pub waypoints: Option<Vec<Vec<f64>>>,
    /// Speed along the waypoints [m/s].
    pub speed: Option<f64>,
    /// Return to the first waypoint and repeat (default false).
    #[serde(default)]
    pub looped: bool,
}

/// `[connectivity]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectivityFile {
    /// E(0) as ordered pairs, 0-based.
    pub links: Vec<[usize; 2]>,
    /// "directed" (default; the link enters B_i only) or "undirected".
    #[serde(default)]
    pub mode: LinkModeFile,
}

/// How links enter the local barriers.
#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkModeFile {
    /// (i, j) enters B_i only.
    #[default]
    Directed,
    /// Both endpoints.
    Undirected,
}

/// `[leader]`: the virtual leader (44), ṗ0 = q0, q̇0 = 0.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeaderFile {
    /// p0(0) [m].
    pub p: Vec<f64>,
    /// q0 [m/s].
    pub q: Vec<f64>,
    /// Informed agents sense the leader only within R (default false: a
    /// virtual leader is a broadcast reference, always heard).
    #[serde(default)]
    pub range_limited: bool,
}

// The tagged tables. serde's `#[serde(tag = "...")]` buffers the table and
// then reports a wrong field type without the field's name ("invalid type:
// string \"8\", expected usize" under `[placement]`); these impls split off
// the tag and deserialize the rest through `toml::Value`, which names the key.

/// A table tagged by `tag`: the tag's value and the remaining fields.
fn split_tag<'de, D: Deserializer<'de>>(d: D, tag: &'static str) -> Result<(String, toml::Table), D::Error> {
    let mut table = toml::Table::deserialize(d)?;
    match table.remove(tag) {
        Some(toml::Value::String(s)) => Ok((s, table)),
        Some(other) => Err(D::Error::custom(format!("`{tag}` must be a string (got {other})"))),
        None => Err(D::Error::missing_field(tag)),
    }
}

/// One variant's fields; an error names the key it is about.
fn fields<T: DeserializeOwned, E: de::Error>(rest: toml::Table) -> Result<T, E> {
    T::deserialize(toml::Value::Table(rest)).map_err(|e| E::custom(e.to_string().trim_end().replace('\n', " ")))
}

/// A variant without fields: any field is unknown.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoFields {}

/// `impl Deserialize` for an enum tagged by `$tag`, from one list of
/// `"value" => Variant` (no fields) or `"value" => Variant(FieldsStruct)`;
/// the same list names the expected values of an unknown tag.
macro_rules! tagged {
    ($ty:ident by $tag:literal $(else $other:ident if $known:path)? { $($value:literal => $variant:ident $(($fields:ty))?),+ $(,)? }) => {
        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                const NAMES: &[&str] = &[$($value),+];
                let (value, rest) = split_tag(d, $tag)?;
                match value.as_str() {
                    $($value => tagged!(@variant rest, $ty::$variant $(, $fields)?),)+
                    other => {
                        $(return match $known(other, NAMES) {
                            Ok(()) => Ok($ty::$other(other.to_owned(), rest)),
                            Err(message) => Err(D::Error::custom(message)),
                        };)?
                        #[allow(unreachable_code)]
                        Err(D::Error::unknown_variant(other, NAMES))
                    }
                }
            }
        }
    };
    (@variant $rest:ident, $variant:path) => { fields::<NoFields, _>($rest).map(|_| $variant) };
    (@variant $rest:ident, $variant:path, $fields:ty) => { fields::<$fields, _>($rest).map($variant) };
}

tagged!(DynamicsFile by "model" else Registered if crate::registry::check_model {
    "double_integrator" => DoubleIntegrator,
    "quadratic_drag" => QuadraticDrag(QuadraticDragFile),
});
tagged!(ConstraintFile by "kind" { "disc" => Disc(DiscFile), "half_plane" => HalfPlane(HalfPlaneFile), "none" => None });
tagged!(NominalFile by "kind" else Registered if crate::registry::check_nominal {
    "swap" => Swap(SwapFile),
    "flocking" => Flocking(FlockingFile),
    "formation" => Formation(FormationFile),
    "consensus" => Consensus(FormationFile),
});
tagged!(PlacementFile by "kind" { "circle" => Circle(CircleFile), "random" => Random(RandomFile) });
