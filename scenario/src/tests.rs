//! One test case per validation rule: each mutation of a valid scenario must
//! be rejected with the right place and rule.

use std::path::Path;

use super::{LoadError, Scenario};

/// A valid two-agent scenario, mutated by every case here and by the hash
/// tests.
pub(crate) const BASE: &str = r#"
dim = 2
[simulation]
duration = 1.0
dt = 0.001
[barrier]
R = 2.0
r = 0.3
r0 = 1.0
eps = 1.0
eps1 = 1.0
alpha = 1.0
gamma = 0.1
kappa = 8.0
[defaults]
dynamics = { model = "double_integrator" }
constraint = { kind = "disc", radius = 3.0 }
nominal = { kind = "swap", k1 = 1.0, k2 = 1.0 }
[[agents]]
p = [-1.0, 0.0]
swap_with = 1
[[agents]]
p = [1.0, 0.0]
swap_with = 0
[[obstacles]]
p = [0.0, 1.5]
"#;

fn load(text: &str) -> Result<Scenario, LoadError> {
    Scenario::from_toml(Path::new("case.toml"), text)
}

/// Asserts the text is rejected and the message names `place` and `rule`.
fn rejects(text: &str, place: &str, rule: &str) {
    match load(text) {
        Ok(_) => panic!("accepted, expected {place}: {rule}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("case.toml"), "no file name in: {msg}");
            assert!(msg.contains(place), "no place `{place}` in: {msg}");
            assert!(msg.contains(rule), "no rule `{rule}` in: {msg}");
        }
    }
}

fn with(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "base lacks {from}");
    BASE.replacen(from, to, 1)
}

#[test]
fn the_base_case_is_valid() {
    let s = load(BASE).expect("valid");
    assert_eq!(s.initial.len(), 2);
    assert_eq!(s.ticks(), 1000);
}

#[test]
fn dim_must_be_2_or_3() {
    rejects(&with("dim = 2", "dim = 4"), "dim", "must be 2 or 3");
}

#[test]
fn duration_must_be_positive() {
    rejects(&with("duration = 1.0", "duration = -1.0"), "simulation.duration", "finite and > 0");
}

#[test]
fn dt_must_be_finite() {
    rejects(&with("dt = 0.001", "dt = nan"), "simulation.dt", "finite and > 0");
}

#[test]
fn dt_must_not_exceed_duration() {
    rejects(&with("dt = 0.001", "dt = 2.0"), "simulation.dt", "must not exceed the duration");
}

#[test]
fn sensing_range_must_be_positive() {
    rejects(&with("R = 2.0", "R = -2.0"), "barrier.R", "finite and > 0");
}

#[test]
fn r_must_be_below_r0() {
    rejects(&with("r = 0.3", "r = 1.0"), "barrier.r0", "r < r0 < R");
}

#[test]
fn r0_must_be_below_sensing_range() {
    rejects(&with("r0 = 1.0", "r0 = 2.0"), "barrier.r0", "r < r0 < R");
}

#[test]
fn gamma_must_be_positive() {
    rejects(&with("gamma = 0.1", "gamma = 0.0"), "barrier.gamma", "finite and > 0");
}

#[test]
fn kappa_must_be_finite() {
    rejects(&with("kappa = 8.0", "kappa = inf"), "barrier.kappa", "finite and > 0");
}

#[test]
fn r1_is_required_with_connectivity() {
    rejects(&format!("{BASE}\n[connectivity]\nlinks = [[0, 1]]\n"), "barrier.r1", "required");
}

#[test]
fn r1_must_lie_between_r_and_sensing_range() {
    rejects(&with("kappa = 8.0", "kappa = 8.0\nr1 = 2.5"), "barrier.r1", "r < r1 < R");
}

#[test]
fn agents_beyond_capacity_are_rejected() {
    let text = BASE.split("[[agents]]").next().unwrap_or_default().to_string()
        + "[placement]\nkind = \"circle\"\ncount = 1000002\nradius = 500.0\n";
    rejects(&text.replace("radius = 3.0", "radius = 1000.0"), "placement.count", "capacity");
}

#[test]
fn obstacles_beyond_capacity_are_rejected() {
    let mut text = BASE.to_string();
    for k in 0..70 {
        text.push_str(&format!("[[obstacles]]\np = [{}.0, 50.0]\n", k * 2));
    }
    rejects(&text.replace("radius = 3.0", "radius = 500.0"), "obstacles", "capacity");
}

#[test]
fn circle_count_must_be_even() {
    let text = BASE.split("[[agents]]").next().unwrap_or_default().to_string()
        + "[placement]\nkind = \"circle\"\ncount = 3\nradius = 1.5\n";
    rejects(&text, "placement.count", "must be even");
}

#[test]
fn placement_and_agents_are_exclusive() {
    rejects(&format!("{BASE}\n[placement]\nkind = \"circle\"\ncount = 2\nradius = 1.0\n"), "placement", "not both");
}

#[test]
fn at_least_one_agent() {
    let text = BASE.split("[[agents]]").next().unwrap_or_default().to_string();
    rejects(&text, "agents", "at least one agent");
}

#[test]
fn vectors_must_have_dim_components() {
    rejects(&with("p = [-1.0, 0.0]", "p = [-1.0, 0.0, 2.0]"), "agents[0].p", "must have 2 components");
}

#[test]
fn duplicate_positions_are_outside_the_safe_set() {
    rejects(&with("p = [1.0, 0.0]", "p = [-1.0, 0.0]"), "agents[0] and agents[1]", "must start inside C_ij");
}

#[test]
fn agents_must_start_inside_their_constraint() {
    rejects(&with("p = [1.0, 0.0]", "p = [3.5, 0.0]"), "agents[1]", "must start inside its constraint");
}

#[test]
fn agents_must_start_clear_of_obstacles() {
    rejects(&with("p = [0.0, 1.5]", "p = [-1.1, 0.0]"), "agents[0] and obstacles[0]", "must start inside C_ij");
}

#[test]
fn approaching_too_fast_is_outside_the_safe_set() {
    // d > r but z¹ < 0: closing at 5 m/s at d = 0.4.
    let text = with("p = [1.0, 0.0]", "p = [-0.6, 0.0]\nq = [-5.0, 0.0]");
    rejects(&text, "agents[0] and agents[1]", "z¹");
}

#[test]
fn unknown_fields_are_rejected() {
    rejects(&with("kappa = 8.0", "kappa = 8.0\nkapa = 9.0"), "unknown field `kapa`", "line");
}

#[test]
fn unknown_dynamics_model_is_rejected() {
    rejects(
        &with("model = \"double_integrator\"", "model = \"unicycle\""),
        "unknown variant `unicycle`",
        "double_integrator",
    );
}

#[test]
fn unknown_controller_is_rejected() {
    rejects(&with("kind = \"swap\"", "kind = \"pid\""), "unknown variant `pid`", "swap");
}

#[test]
fn missing_fields_are_rejected() {
    rejects(&with("kappa = 8.0\n", ""), "`barrier.kappa`", "required field(s) missing");
}

#[test]
fn every_missing_field_is_named_at_once() {
    let text = with("kappa = 8.0\n", "").replacen("gamma = 0.1\n", "", 1).replacen("duration = 1.0\n", "", 1);
    rejects(&text, "3 required field(s) missing: `simulation.duration`, `barrier.gamma`, `barrier.kappa`", "case.toml");
}

#[test]
fn huge_parameters_are_bounded() {
    rejects(&with("gamma = 0.1", "gamma = 1e308"), "barrier.gamma", "at most 1e6 in magnitude (got 1e308)");
    rejects(&with("kappa = 8.0", "kappa = 1e7"), "barrier.kappa", "at most 1e6");
    rejects(&with("p = [1.0, 0.0]", "p = [1e300, 0.0]"), "agents[1].p", "at most 1e6");
}

#[test]
fn wrong_types_are_rejected() {
    rejects(&with("gamma = 0.1", "gamma = \"0.1\""), "invalid type", "gamma");
}

#[test]
fn malformed_toml_is_rejected() {
    rejects(&with("dim = 2", "dim = = 2"), "TOML parse error", "line 2");
}

#[test]
fn empty_files_are_rejected() {
    rejects("  \n", "the file is empty", "case.toml");
}

#[test]
fn links_must_join_two_agents() {
    let text = with("kappa = 8.0", "kappa = 8.0\nr1 = 1.5") + "\n[connectivity]\nlinks = [[0, 0]]\n";
    rejects(&text, "connectivity.links[0]", "two different agents");
}

#[test]
fn links_must_start_within_sensing_range() {
    let text = with("kappa = 8.0", "kappa = 8.0\nr1 = 1.5").replace("p = [1.0, 0.0]", "p = [1.5, 0.0]")
        + "\n[connectivity]\nlinks = [[0, 1]]\n";
    rejects(&text, "connectivity link [0, 1]", "d < R");
}

#[test]
fn informed_agents_need_a_leader() {
    rejects(&with("swap_with = 1", "swap_with = 1\ninformed = true"), "agents[0].informed", "needs a [leader]");
}

#[test]
fn swap_needs_a_partner_or_target() {
    rejects(&with("swap_with = 1\n", ""), "agents[0]", "needs swap_with or target");
}

#[test]
fn swap_partner_must_be_another_agent() {
    rejects(&with("swap_with = 1", "swap_with = 0"), "agents[0].swap_with", "another agent");
}

#[test]
fn half_plane_normal_must_be_non_zero() {
    rejects(
        &with(
            "constraint = { kind = \"disc\", radius = 3.0 }",
            "constraint = { kind = \"half_plane\", normal = [0.0, 0.0], offset = 2.0 }",
        ),
        "defaults.constraint.normal",
        "non-zero",
    );
}

#[test]
fn obstacles_take_one_motion() {
    rejects(&with("p = [0.0, 1.5]", "p = [0.0, 1.5]\nspeed = 1.0"), "obstacles[0]", "exactly one of");
}

#[test]
fn looped_applies_only_to_a_path() {
    rejects(&with("p = [0.0, 1.5]", "p = [0.0, 1.5]\nlooped = true"), "obstacles[0].looped", "only to a path");
}

#[test]
fn waypoints_need_two_points() {
    rejects(
        &with("p = [0.0, 1.5]", "waypoints = [[0.0, 1.5]]\nspeed = 1.0"),
        "obstacles[0].waypoints",
        "at least 2 points",
    );
}

#[test]
fn drag_must_be_non_negative() {
    rejects(
        &with(
            "dynamics = { model = \"double_integrator\" }",
            "dynamics = { model = \"quadratic_drag\", drag = -0.1, gain = 1.0, gain_fade = 0.0 }",
        ),
        "defaults.dynamics.drag",
        "≥ 0",
    );
}

#[test]
fn wrong_types_in_tagged_tables_name_the_key() {
    rejects(&with("k1 = 1.0", "k1 = \"fast\""), "expected f64 in `k1`", "line 18");
}

#[test]
fn fields_of_a_variant_without_fields_are_unknown() {
    rejects(&with("integrator\"", "integrator\", drag = 0.1"), "unknown field `drag`", "line 16");
}

#[test]
fn a_tag_must_be_a_string() {
    rejects(&with("kind = \"swap\"", "kind = 3"), "`kind` must be a string", "line 18");
}

#[test]
fn long_values_are_cut() {
    let long = format!("p = [{}]", vec!["1.0"; 500].join(", "));
    let msg = load(&with("p = [-1.0, 0.0]", &long)).map(|_| ()).unwrap_err().to_string();
    assert!(msg.contains("agents[0].p: must have 2 components") && msg.contains('…'), "{msg}");
    assert!(msg.len() < 400, "{} chars: {msg}", msg.len());
}

#[test]
fn many_problems_are_counted_not_all_listed() {
    let text = BASE
        .replace("p = [-1.0, 0.0]", "p = [-1.0, 0.0, 0.0]\nq = [0.0]\ntarget = [0.0]\noffset = [0.0]")
        .replace("p = [1.0, 0.0]", "p = [1.0, 0.0, 0.0]\nq = [0.0]\ntarget = [0.0]\noffset = [0.0]")
        .replace("p = [0.0, 1.5]", "p = [0.0, 1.5, 0.0]")
        .replace("duration = 1.0", "duration = -1.0")
        .replace("gamma = 0.1", "gamma = nan")
        .replace("kappa = 8.0", "kappa = inf");
    let msg = load(&text).map(|_| ()).unwrap_err().to_string();
    assert!(msg.contains("14 problem(s)") && msg.contains("… and 4 more"), "{msg}");
    assert_eq!(msg.lines().count(), 12, "{msg}");
}

#[test]
fn u_max_defaults_to_none_and_an_agent_overrides_the_safety_table() {
    assert_eq!(load(BASE).expect("valid").u_max, vec![None, None]);
    let text = format!("{}\n[safety]\nu_max = 5.0\n", with("swap_with = 1\n", "swap_with = 1\nu_max = 2.5\n"));
    assert_eq!(load(&text).expect("valid").u_max, vec![Some(2.5), Some(5.0)]);
    // (the file's tail, the place named)
    let table = [
        ("[safety]\nu_max = 0.0", "safety.u_max"),
        ("[safety]\nu_max = -3.0", "safety.u_max"),
        ("[safety]\nu_max = nan", "safety.u_max"),
        ("[safety]\nu_max = inf", "safety.u_max"),
    ];
    for (tail, place) in table {
        rejects(&format!("{BASE}\n{tail}\n"), place, "finite and > 0");
    }
    rejects(&with("swap_with = 0\n", "swap_with = 0\nu_max = -1.0\n"), "agents[1].u_max", "finite and > 0");
    rejects(&format!("{BASE}\n[safety]\nu_max = \"fast\"\n"), "u_max", "invalid type");
}
