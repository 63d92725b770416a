use std::path::Path;

use super::*;

/// Cases drawn per test: every family and both dimensions many times over.
const CASES: usize = 200;

#[test]
fn the_same_seed_gives_the_same_text_and_another_seed_another() {
    for case in 0..20 {
        assert_eq!(scene(11, case, 6.0).render(), scene(11, case, 6.0).render());
        assert_ne!(scene(11, case, 6.0).render(), scene(12, case, 6.0).render());
    }
    assert_ne!(scene(11, 0, 6.0).render(), scene(11, 1, 6.0).render());
}

#[test]
fn every_case_is_a_valid_scenario_within_the_documented_ranges() {
    let mut families = Vec::new();
    let mut dims = [0; 4];
    for case in 0..CASES {
        let s = scene(5, case, 6.0);
        let sc = s.resolve(Path::new("case.toml")).unwrap_or_else(|e| panic!("case {case}: {e}\n{}", s.render()));
        let n = s.agents.len();
        assert!((AGENTS.0..=AGENTS.1).contains(&n), "case {case}: N = {n}");
        assert!((MIN_DISTANCE.0..=MIN_DISTANCE.1).contains(&s.r), "case {case}: r = {}", s.r);
        assert!((SENSING_RANGE.0..=SENSING_RANGE.1).contains(&s.sensing_range));
        assert!(s.obstacles.len() <= MAX_OBSTACLES);
        assert!(s.u_max.is_none_or(|u| (U_MAX.0..=U_MAX.1).contains(&u)));
        assert_eq!((sc.duration, sc.dt, sc.system.n_agents()), (6.0, 0.001, n));
        assert!(sc.initial.iter().all(|x| x.q == Vec3::zeros()), "case {case}: starts at rest");
        assert!(sc.targets.iter().all(Option::is_some), "case {case}: every agent has a goal");
        clear_of_each_other(&s, case);
        inside_the_region(&s, case);
        families.push(s.family);
        dims[s.dim] += 1;
    }
    assert!(Family::ALL.iter().all(|f| families.contains(f)), "every family drawn");
    let share = dims[3] as f64 / CASES as f64;
    assert!((0.2..0.45).contains(&share), "about a third 3-D: {share}");
}

/// Starts (and targets) r + CLEARANCE apart and from every obstacle.
fn clear_of_each_other(s: &Scene, case: usize) {
    let need = s.r + CLEARANCE - 1e-9;
    for (i, a) in s.agents.iter().enumerate() {
        for b in &s.agents[i + 1..] {
            assert!((a.p - b.p).norm() >= need, "case {case}: starts {} apart", (a.p - b.p).norm());
            assert!((a.target - b.target).norm() >= need, "case {case}: targets too close");
        }
        for o in &s.obstacles {
            assert!((a.p - o).norm() >= need && (a.target - o).norm() >= need, "case {case}: an obstacle too close");
        }
        if s.dim == 2 {
            assert!(a.p.z == 0.0 && a.target.z == 0.0);
        }
    }
}

/// Every start and target at least 1 m inside the constraint.
fn inside_the_region(s: &Scene, case: usize) {
    for p in s.agents.iter().flat_map(|a| [a.p, a.target]) {
        let slack = match s.region {
            super::Region::None => f64::INFINITY,
            super::Region::Disc { radius } => radius - p.norm(),
            super::Region::HalfPlane { normal, offset } => offset - normal.normalize().dot(&p),
        };
        assert!(slack >= REGION_MARGIN.0 - 0.01, "case {case}: slack {slack}");
    }
}

/// Every generated case is one `world check` accepts in the guarded mode
/// (docs/design.md §21: double integrators, static obstacles, a start in
/// the invariant set), so a falsifier campaign with no unsafe guarded run
/// is evidence for `world check`'s soundness: no accepted scenario broke.
#[test]
fn every_case_is_inside_the_guarantee_in_the_guarded_mode() {
    for case in 0..CASES {
        let s = scene(5, case, 6.0);
        let mut sc = s.resolve(Path::new("case.toml")).unwrap_or_else(|e| panic!("case {case}: {e}"));
        assert_eq!(sc.system.safety.mode, safeswarm_control::sampled::SafetyMode::Guarded, "no mode: guarded");
        sc.system.safety.mode = safeswarm_control::sampled::SafetyMode::Guarded;
        let g = crate::guarantee::guarantee(&sc);
        assert!(g.holds, "case {case}: {:?}\n{}", g.reasons, s.render());
    }
}
