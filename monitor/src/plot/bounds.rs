//! What a recording may make its readers allocate and its figures draw
//! (docs/runtime.md §12, "Reading a recording"): at most
//! [`MAX_AGENTS_IN_PROCESS`] agents (any run's, since an in-process run of
//! more agents than the wire carries records too), [`MAX_OBSTACLES`] obstacles and [`MAX_LINKS`] links (the runtime's
//! capacities), no more ticks than the file's rows can fill, and every
//! length within [`MAX_EXTENT`]. A recording beyond them is refused naming
//! the field, before anything is allocated for it or drawn.

use safeswarm_scenario::capacity::{MAX_AGENTS_IN_PROCESS, MAX_LINKS, MAX_OBSTACLES};

/// Largest magnitude of a recorded position, radius or distance bound
/// (r, R, disc centres and radii, targets) [m]; default 1e6 m, the
/// scenario's own bound on a placement (`MAX_PARAMETER`,
/// docs/scenario-format.md). Beyond it a figure's axis would overflow.
pub(crate) const MAX_EXTENT: f64 = 1e6;

/// Largest magnitude of a recorded time [s]: 1e15 s, beyond any run of at
/// most 1e9 ticks of dt ≤ 1e6 s (docs/scenario-format.md).
pub(crate) const MAX_TIME: f64 = 1e15;

/// Largest magnitude of any other recorded figure drawn (c, h⁰, B, ‖δ‖,
/// closest d, u, ln H, the certificate margin; unitless or in its own
/// unit): 1e100. Two values of opposite sign beyond it span more than an
/// f64 can hold, and the chart's axis never ends. A missing value (NaN) or
/// ±∞ (a value undefined at that tick) is left out of the chart instead.
pub(crate) const MAX_FIGURE: f64 = 1e100;

/// A figure within ±[`MAX_FIGURE`], or NaN or ±∞.
pub(crate) fn figure(v: f64) -> bool {
    !v.is_finite() || v.abs() <= MAX_FIGURE
}

/// `n_agents` within the runtime's capacity [`MAX_AGENTS_IN_PROCESS`].
pub(crate) fn agents(n: u64) -> Result<usize, String> {
    match usize::try_from(n) {
        Ok(0) => Err("n_agents must be positive".into()),
        Ok(n) if n <= MAX_AGENTS_IN_PROCESS => Ok(n),
        _ => Err(format!("n_agents {n} exceeds the capacity {MAX_AGENTS_IN_PROCESS} (docs/runtime.md §12)")),
    }
}

/// A list of `what` of `len` entries within `capacity`.
fn counted(what: &str, len: usize, capacity: usize) -> Result<(), String> {
    if len > capacity {
        return Err(format!("{len} {what} exceed the capacity {capacity} (docs/runtime.md §12)"));
    }
    Ok(())
}

/// The sidecar's `edges` and `obstacles` within [`MAX_LINKS`] and [`MAX_OBSTACLES`].
pub(crate) fn lists(edges: usize, obstacles: usize) -> Result<(), String> {
    counted("edges", edges, MAX_LINKS)?;
    counted("obstacles", obstacles, MAX_OBSTACLES)
}

/// A radius `name` = `v`: finite, > 0 and at most [`MAX_EXTENT`].
pub(crate) fn radius(name: &str, v: f64) -> Result<f64, String> {
    if v > 0.0 && v <= MAX_EXTENT {
        return Ok(v);
    }
    Err(format!("{name} must be finite, > 0 and at most {MAX_EXTENT:e} m (got {v:e})"))
}

/// A coordinate within ±[`MAX_EXTENT`] (NaN, a missing value, passes).
pub(crate) fn coordinate(v: f64) -> bool {
    v.is_nan() || v.abs() <= MAX_EXTENT
}

/// A point `name`: every coordinate finite and within ±[`MAX_EXTENT`].
pub(crate) fn point(name: &str, p: &[f64]) -> Result<(), String> {
    if p.iter().all(|v| v.is_finite() && v.abs() <= MAX_EXTENT) {
        return Ok(());
    }
    Err(format!("{name} {p:?} must be finite numbers of at most {MAX_EXTENT:e} m in magnitude"))
}

/// A time within ±[`MAX_TIME`] (NaN, a missing value, passes).
pub(crate) fn time(v: f64) -> bool {
    v.is_nan() || v.abs() <= MAX_TIME
}

/// Frames of `n` agents may hold at most twice the agent rows read so far
/// (a tick has one row per agent; half of them may be missing): `ticks`
/// frames exist and a new one begins after `rows` agent rows.
pub(crate) fn another_tick(ticks: usize, rows: usize, n: usize) -> Result<(), String> {
    if ticks.saturating_mul(n) <= rows.saturating_mul(2) {
        return Ok(());
    }
    Err(format!(
        "n_agents {n} is more than the file's rows can hold: tick {} begins after {rows} agent rows \
         (one row per agent per tick)",
        ticks + 1
    ))
}

/// At the end: at least `n` agent rows were read.
pub(crate) fn enough_rows(rows: usize, n: usize) -> Result<(), String> {
    if rows >= n {
        return Ok(());
    }
    Err(format!("n_agents {n} is more than the file's {rows} agent rows can hold (one row per agent per tick)"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn n_agents_within_the_capacity() {
        let cases: [(u64, Result<usize, &str>); 7] = [
            (1, Ok(1)),
            (1025, Ok(1025)),
            (1_000_000, Ok(1_000_000)),
            (0, Err("n_agents must be positive")),
            (1_000_001, Err("n_agents 1000001 exceeds the capacity 1000000")),
            (10_000_000, Err("n_agents 10000000 exceeds the capacity 1000000")),
            (1 << 61, Err("n_agents 2305843009213693952 exceeds the capacity 1000000")),
        ];
        for (n, want) in cases {
            match (agents(n), want) {
                (Ok(got), Ok(want)) => assert_eq!(got, want),
                (Err(got), Err(want)) => assert!(got.starts_with(want), "{n}: {got}"),
                (got, want) => panic!("{n}: {got:?}, want {want:?}"),
            }
        }
    }

    #[test]
    fn radii_finite_positive_and_bounded() {
        for (v, ok) in [(0.3, true), (1e6, true), (0.0, false), (-1.0, false), (1e308, false), (f64::NAN, false)] {
            assert_eq!(radius("r", v).is_ok(), ok, "{v}");
        }
        for (v, ok) in [(f64::INFINITY, false), (1e6 + 1.0, false)] {
            assert_eq!(radius("R", v).is_ok(), ok, "{v}");
        }
        assert!(radius("R", 1e308).unwrap_err().starts_with("R must be finite"));
    }

    #[test]
    fn coordinates_and_points_within_the_extent() {
        for (v, ok) in [(0.0, true), (-1e6, true), (f64::NAN, true), (1e308, false), (f64::NEG_INFINITY, false)] {
            assert_eq!(coordinate(v), ok, "{v}");
        }
        assert!(point("target", &[1.0, -2.0]).is_ok());
        assert!(point("target", &[1.0, f64::NAN]).is_err());
        assert!(point("disc centre", &[2e6, 0.0]).is_err());
        assert!(time(1e9) && time(f64::NAN) && !time(1e308) && !time(f64::INFINITY));
        assert!(figure(1e100) && figure(-1e100) && figure(f64::INFINITY) && figure(f64::NAN));
        assert!(!figure(1e308) && !figure(-1.1e100));
    }

    #[test]
    fn lists_within_the_capacities() {
        assert!(lists(4096, 64).is_ok());
        assert!(lists(4097, 0).unwrap_err().starts_with("4097 edges exceed the capacity 4096"));
        assert!(lists(0, 65).unwrap_err().starts_with("65 obstacles exceed the capacity 64"));
    }

    #[test]
    fn ticks_no_more_than_the_rows_fill() {
        // A full recording of 8 agents: tick k begins after 8k rows.
        assert!((0..100).all(|k| another_tick(k, 8 * k, 8).is_ok()));
        // Half the rows missing still passes; fewer does not.
        assert!(another_tick(10, 40, 8).is_ok());
        assert!(another_tick(10, 39, 8).is_err());
        // 1000 agents promised, 8 rows a tick.
        let e = another_tick(1, 8, 1000).unwrap_err();
        assert!(e.starts_with("n_agents 1000 is more than the file's rows can hold: tick 2"), "{e}");
        assert!(enough_rows(8, 8).is_ok());
        assert!(enough_rows(48, 1000).unwrap_err().starts_with("n_agents 1000 is more than the file's 48"));
    }
}
