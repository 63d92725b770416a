//! The held-command stage on the case that found it: the crossing in
//! sampled mode, every agent running its own rule each tick (in process),
//! except that agent 1's command of tick 899 stays in force for 190 ticks,
//! as a real-time world holds the last command of an agent whose next ones
//! are late (short of the 200 missed deadlines that make it hung).

use std::path::Path;

use safeswarm_control::sampled::SafetyMode;

use super::*;

/// The crossing in sampled mode.
fn crossing() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/crossing.toml");
    Scenario::load(&path).expect("crossing").with_safety_mode(Some(SafetyMode::Sampled))
}

/// The held agent, the first held tick and how many ticks it is held.
const HELD: (usize, u64, u64) = (1, 900, 190);

/// Ticks simulated: the hold and what follows it, to the closest approach.
const TICKS: u64 = 2600;

/// What a run of [`TICKS`] ticks came to: the smallest distance between
/// two agents and between an agent and an obstacle [m], the smallest c_i
/// of any agent, and the ticks whose held command the stage replaced.
#[derive(Debug)]
struct Closest {
    agents: f64,
    obstacles: f64,
    c: f64,
    replaced: u64,
}

/// Runs the crossing with agent [`HELD`]'s command held; with the stage
/// when `staged`.
fn run(staged: bool) -> Closest {
    let s = crossing();
    let mut truth = Truth::new(&s);
    let (held, from, ticks) = HELD;
    let mut frozen = Vec3::zeros();
    let mut scratch = Vec::new();
    let mut out = Closest { agents: f64::INFINITY, obstacles: f64::INFINITY, c: f64::INFINITY, replaced: 0 };
    for k in 0..TICKS {
        let mut u = truth.own_controls(&s);
        if k == from - 1 {
            frozen = u[held];
        }
        if (from..from + ticks).contains(&k) {
            u[held] = frozen;
            if staged && let Some(o) = check(&s, &truth, held, &frozen, &mut scratch).expect("the rule's control") {
                u[held] = o.u;
                out.replaced += 1;
            }
        }
        truth.step(&s, &u);
        let (agents, obstacles) = (truth.agents(), truth.obstacles());
        for (i, a) in agents.iter().enumerate() {
            out.c = out.c.min(s.system.agents[i].constraint.evaluate(&a.p, &a.q).c);
            for b in &agents[i + 1..] {
                out.agents = out.agents.min((a.p - b.p).norm());
            }
            for o in obstacles {
                out.obstacles = out.obstacles.min((a.p - o.p).norm());
            }
        }
    }
    out
}

/// r of the crossing [m].
const R: f64 = 0.3;

#[test]
fn a_command_held_past_its_check_collides_and_the_stage_keeps_it_apart() {
    let unstaged = run(false);
    assert!(unstaged.agents < R, "the premise: the held command alone brings two agents within r: {unstaged:?}");
    let staged = run(true);
    assert!(staged.agents > R && staged.obstacles > R && staged.c > 0.0, "{staged:?}");
    assert!(staged.replaced > 0 && staged.replaced < HELD.2, "the stage replaced some held ticks, not all: {staged:?}");
}

#[test]
fn the_rules_own_command_passes_the_stage_where_it_meets_s1() {
    // On the truth of tick 900 of the fault-free crossing, each agent's own
    // command is checked: it passes exactly when it meets (S1) there, and
    // a replacement is the rule's own control, so for an agent whose
    // command fails (S1) the stage gives back the very same command.
    let s = crossing();
    let mut truth = Truth::new(&s);
    for _ in 0..HELD.1 {
        let u = truth.own_controls(&s);
        truth.step(&s, &u);
    }
    let own = truth.own_controls(&s);
    let mut scratch = Vec::new();
    for (i, u) in own.iter().enumerate() {
        let (p, _) = truth.perceive(&s, i, &mut scratch);
        let meets = safeswarm_control::hold::meets_one_tick(&s.system, i, &p, u);
        let staged = check(&s, &truth, i, u, &mut scratch).expect("the rule's control");
        assert_eq!(staged.is_none(), meets, "agent {i}");
        if let Some(o) = staged {
            assert_eq!(o.u, *u, "agent {i}: the rule's choice is its own command");
        }
    }
}
