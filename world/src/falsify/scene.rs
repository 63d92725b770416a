//! A generated scenario as data ([`Scene`]) and as the scenario text it
//! stands for ([`Scene::render`]): the text is what a run parses and
//! what a counterexample file holds, so a file reproduces its run
//! exactly. Shrinking edits the data (drops an agent or an obstacle, cuts
//! the duration) and renders again.

use std::fmt::Write as _;
use std::path::Path;

use safeswarm_control::Vec3;
use safeswarm_scenario::{LoadError, Scenario};

/// The scenario families of the generator (docs/falsify.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Agents on a circle (a sphere in 3-D), each bound for its antipode.
    Antipodal,
    /// Random starts and random targets in a box.
    Random,
    /// Two or four streams of agents crossing the centre.
    Crossing,
    /// Two or three dense clusters, each bound for the next one's place.
    Clusters,
}

impl Family {
    /// Every family.
    pub const ALL: [Family; 4] = [Family::Antipodal, Family::Random, Family::Crossing, Family::Clusters];

    /// Its name in the scenario's description and the reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Family::Antipodal => "antipodal",
            Family::Random => "random",
            Family::Crossing => "crossing",
            Family::Clusters => "clusters",
        }
    }
}

/// The individual constraint every agent shares (`[defaults] constraint`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Region {
    /// No constraint.
    None,
    /// ‖p‖ < radius [m] about the origin.
    Disc {
        /// ρ [m].
        radius: f64,
    },
    /// n̂ᵀp < offset [m].
    HalfPlane {
        /// n (as written; the scenario normalises it).
        normal: Vec3,
        /// w [m].
        offset: f64,
    },
}

/// One agent: its start (at rest) and its swap target [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    /// p_i(0) [m].
    pub p: Vec3,
    /// p_i* [m].
    pub target: Vec3,
}

/// A generated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The scenario's name.
    pub name: String,
    /// Free text: the family, the seed and the case.
    pub description: String,
    /// The family it was drawn from.
    pub family: Family,
    /// 2 or 3.
    pub dim: usize,
    /// [s].
    pub duration: f64,
    /// R [m].
    pub sensing_range: f64,
    /// r [m].
    pub r: f64,
    /// The swap gains k1 [1/s²], k2 [1/s].
    pub gains: (f64, f64),
    /// The shared constraint.
    pub region: Region,
    /// The agents, in index order.
    pub agents: Vec<Placed>,
    /// Static obstacles [m].
    pub obstacles: Vec<Vec3>,
    /// Every agent's actuator bound [m/s²], if any.
    pub u_max: Option<f64>,
    /// The right-hand escape (docs/design.md §16).
    pub escape: bool,
}

/// The barrier parameters other than R and r, the shipped scenarios'
/// (docs/scenario-format.md §3): r0 = 1 m, ε = ε1 = α = 1, γ = 0.1, κ = 8.
pub const FIXED_BARRIER: &str = "r0 = 1.0\neps = 1.0\neps1 = 1.0\nalpha = 1.0\ngamma = 0.1\nkappa = 8.0\n";

/// The tick of every generated scenario [s] (0.001).
pub const DT: f64 = 0.001;

impl Scene {
    /// The scenario text (TOML).
    #[must_use]
    pub fn render(&self) -> String {
        let mut s = format!("name = \"{}\"\ndescription = \"{}\"\ndim = {}\n\n", self.name, self.description, self.dim);
        let _ = write!(s, "[simulation]\nduration = {}\ndt = {}\n\n", num(self.duration), num(DT));
        let _ = write!(s, "[barrier]\nR = {}\nr = {}\n{FIXED_BARRIER}\n", num(self.sensing_range), num(self.r));
        s.push_str("[defaults]\ndynamics = { model = \"double_integrator\" }\n");
        let _ = writeln!(s, "constraint = {}", self.constraint());
        let _ =
            write!(s, "nominal = {{ kind = \"swap\", k1 = {}, k2 = {} }}\n\n", num(self.gains.0), num(self.gains.1));
        if self.u_max.is_some() || self.escape {
            s.push_str("[safety]\n");
            if self.escape {
                s.push_str("escape = \"right-hand\"\n");
            }
            if let Some(u) = self.u_max {
                let _ = writeln!(s, "u_max = {}", num(u));
            }
            s.push('\n');
        }
        for a in &self.agents {
            let _ = write!(s, "[[agents]]\np = {}\ntarget = {}\n\n", self.vector(&a.p), self.vector(&a.target));
        }
        for o in &self.obstacles {
            let _ = write!(s, "[[obstacles]]\np = {}\n\n", self.vector(o));
        }
        s
    }

    /// The checked scenario of the text, named `path` in its errors.
    ///
    /// # Errors
    /// The text breaks a rule of the scenario format (a generator bug).
    pub fn resolve(&self, path: &Path) -> Result<Scenario, LoadError> {
        Scenario::from_toml(path, &self.render())
    }

    /// The scene without the agents of `range` (the later ones renumbered).
    #[must_use]
    pub fn without_agents(&self, range: std::ops::Range<usize>) -> Scene {
        let mut s = self.clone();
        s.agents.drain(range);
        s
    }

    /// The scene without obstacle `k`.
    #[must_use]
    pub fn without_obstacle(&self, k: usize) -> Scene {
        let mut s = self.clone();
        s.obstacles.remove(k);
        s
    }

    /// The `[defaults] constraint` inline table.
    fn constraint(&self) -> String {
        match self.region {
            Region::None => r#"{ kind = "none" }"#.into(),
            Region::Disc { radius } => format!(r#"{{ kind = "disc", radius = {} }}"#, num(radius)),
            Region::HalfPlane { normal, offset } => {
                format!(r#"{{ kind = "half_plane", normal = {}, offset = {} }}"#, self.vector(&normal), num(offset))
            }
        }
    }

    /// A vector as a TOML array of `dim` floats.
    fn vector(&self, v: &Vec3) -> String {
        let parts: Vec<String> = v.iter().take(self.dim).map(|x| num(*x)).collect();
        format!("[{}]", parts.join(", "))
    }
}

/// A float as TOML: the shortest text that reads back to the same value,
/// always with a point or an exponent.
fn num(x: f64) -> String {
    format!("{x:?}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> Scene {
        Scene {
            name: "t".into(),
            description: "test".into(),
            family: Family::Random,
            dim: 2,
            duration: 2.0,
            sensing_range: 2.0,
            r: 0.3,
            gains: (1.0, 1.0),
            region: Region::HalfPlane { normal: Vec3::x(), offset: 3.0 },
            agents: vec![
                Placed { p: Vec3::new(-1.0, 0.1, 0.0), target: Vec3::new(1.0, 0.0, 0.0) },
                Placed { p: Vec3::new(1.0, -0.1, 0.0), target: Vec3::new(-1.0, 0.0, 0.0) },
            ],
            obstacles: vec![Vec3::new(0.0, 0.7, 0.0)],
            u_max: Some(7.5),
            escape: true,
        }
    }

    #[test]
    fn the_text_is_a_valid_scenario_of_the_scene() {
        let scene = two();
        let sc = scene.resolve(Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}\n{}", scene.render()));
        assert_eq!(sc.system.n_agents(), 2);
        assert_eq!(sc.obstacles.len(), 1);
        assert_eq!(sc.targets[0], Some(Vec3::new(1.0, 0.0, 0.0)));
        assert_eq!(sc.u_max, vec![Some(7.5); 2]);
        assert_eq!(sc.ticks(), 2000);
        assert!(!scene.render().contains("mode ="), "the mode comes from --safety");
        let fewer = scene.without_agents(0..1).without_obstacle(0);
        let sc = fewer.resolve(Path::new("t.toml")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((sc.system.n_agents(), sc.obstacles.len()), (1, 0));
    }
}
