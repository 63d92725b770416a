//! Time-series figures: c_i(t), ‖u_i(t)‖ and the ln H certificate.

use plotters::prelude::*;

use super::recording::Frame;
use super::series::{MAX_POINTS, decimate, finite_range, padded, robust_range};
use super::style::{self, Entry, Mark, SIZE};
use super::typeset::Canvas;
use super::{DrawResult, Input};

/// Time axis range of the recording.
pub(crate) fn time_range(t: &[f64]) -> (f64, f64) {
    let (lo, hi) = finite_range(t.iter().copied()).unwrap_or((0.0, 1.0));
    if hi > lo { (lo, hi) } else { padded((lo, hi)) }
}

/// Extreme of one per-agent quantity over all rows: (value, agent, t).
fn extreme(
    frames: &[Frame],
    n: usize,
    value: fn(&Frame, usize) -> f64,
    better: fn(f64, f64) -> bool,
) -> Option<(f64, usize, f64)> {
    let mut best: Option<(f64, usize, f64)> = None;
    for f in frames {
        for a in 0..n {
            let v = value(f, a);
            if v.is_finite() && best.is_none_or(|(b, _, _)| better(v, b)) {
                best = Some((v, a, f.t));
            }
        }
    }
    best
}

/// One curve per agent of `value`, with an optional dashed line at 0.
fn per_agent<C: Canvas>(
    input: &Input,
    canvas: &C,
    title: &str,
    y_desc: &str,
    value: fn(&Frame, usize) -> f64,
    zero_line: bool,
) -> DrawResult {
    let frames = &input.rec.frames;
    let n = input.meta.n_agents;
    let t = input.rec.times();
    let all = frames.iter().flat_map(|f| (0..n).map(move |a| value(f, a)));
    let zero = zero_line.then_some(0.0);
    let y = padded(finite_range(all.chain(zero)).unwrap_or((0.0, 1.0)));
    let root = canvas.open(SIZE).into_drawing_area();
    let (main, legend) = style::with_legend(&root)?;
    let mut chart = style::chart(&main, title, time_range(&t), y, "t [s]", y_desc)?;
    let mut entries = Vec::new();
    if zero_line {
        style::hline(&mut chart, 0.0, BLACK.stroke_width(2))?;
    }
    for a in 0..n {
        let color = style::agent_color(a);
        let segs = decimate(&t, |i| value(&frames[i], a), MAX_POINTS);
        style::draw_curve(&mut chart, &segs, color.stroke_width(2))?;
        entries.push(Entry::new(format!("agent {a}"), color, Mark::Line));
    }
    if zero_line {
        entries.push(Entry::new("0", BLACK, Mark::Dashed));
    }
    style::side_legend(&legend, &entries)?;
    root.present()?;
    Ok(())
}

/// `constraints.png`: c_i(t) of every agent with a line at 0 (Fig. 1/3 left).
pub(crate) fn constraints<C: Canvas>(input: &Input, canvas: &C) -> DrawResult {
    let value: fn(&Frame, usize) -> f64 = |f, a| f.c[a];
    let n = input.meta.n_agents;
    let title = match extreme(&input.rec.frames, n, value, |v, b| v < b) {
        Some((v, a, t)) => format!("Constraint c_{{i}}(t): min {v:.4} (agent {a}, t = {t:.2} s)"),
        None => "Constraint c_{i}(t): no finite values".into(),
    };
    per_agent(input, canvas, &title, "c_{i}(t)  [m²]", value, true)
}

/// `control_norm.png`: ‖u_i(t)‖ of every agent (Fig. 5).
pub(crate) fn control_norm<C: Canvas>(input: &Input, canvas: &C) -> DrawResult {
    let value: fn(&Frame, usize) -> f64 = |f, a| f.u_norm[a];
    let n = input.meta.n_agents;
    let title = match extreme(&input.rec.frames, n, value, |v, b| v > b) {
        Some((v, a, t)) => {
            format!("Control norm ‖u_{{i}}(t)‖: max {v:.3} m/s² (agent {a}, t = {t:.2} s)")
        }
        None => "Control norm ‖u_{i}(t)‖: no finite values".into(),
    };
    per_agent(input, canvas, &title, "‖u_{i}(t)‖  [m/s²]", value, false)
}

/// `certificate.png`: ln H(t) above the margin d(ln H)/dt + κN (with 0 line).
pub(crate) fn certificate<C: Canvas>(input: &Input, canvas: &C) -> DrawResult {
    let frames = &input.rec.frames;
    let t = input.rec.times();
    let tr = time_range(&t);
    let root = canvas.open((SIZE.0, SIZE.1 * 5 / 4)).into_drawing_area();
    let (main, legend) = style::with_legend(&root)?;
    let panels = main.split_evenly((2, 1));
    let (q_lo, q_hi) = (0.5, 99.5);
    let clip_note = |clipped: bool| {
        if clipped { format!(", {q_lo}–{q_hi} % range") } else { String::new() }
    };

    let ln_h: Vec<f64> = frames.iter().map(|f| f.ln_h).collect();
    let (lo, hi, clipped) = robust_range(&ln_h, q_lo, q_hi).unwrap_or((0.0, 1.0, false));
    let y_desc = format!("ln H{}", clip_note(clipped));
    let mut chart = style::chart(&panels[0], "Certificate ln H(t)", tr, padded((lo, hi)), "t [s]", &y_desc)?;
    let blue = style::agent_color(0);
    style::draw_curve(&mut chart, &decimate(&t, |i| ln_h[i], MAX_POINTS), blue.stroke_width(2))?;

    let margin: Vec<f64> = frames.iter().map(|f| f.margin).collect();
    let (lo, hi, clipped) = robust_range(&margin, q_lo, q_hi).unwrap_or((0.0, 1.0, false));
    let negative = margin.iter().filter(|m| **m < 0.0).count();
    // κN in parentheses after the margin's formula: "+ κN = 64" read as the margin's value.
    let kn = input.meta.kappa.map_or_else(String::new, |k| format!(" (κN = {})", k * input.meta.n_agents as f64));
    let title = format!("Margin d(ln H)/dt + κN{kn}: negative at {negative} of {} ticks", frames.len());
    let y_desc = format!("margin [1/s]{}", clip_note(clipped));
    let y = padded((lo.min(0.0), hi.max(0.0)));
    let mut chart = style::chart(&panels[1], &title, tr, y, "t [s]", &y_desc)?;
    style::hline(&mut chart, 0.0, BLACK.stroke_width(2))?;
    let orange = style::agent_color(1);
    style::draw_curve(&mut chart, &decimate(&t, |i| margin[i], MAX_POINTS), orange.stroke_width(2))?;

    // Each panel's legend beside it: ln H above, the margin and its 0 below.
    let keys = legend.split_evenly((2, 1));
    style::side_legend(&keys[0], &[Entry::new("ln H", blue, Mark::Line)])?;
    style::side_legend(&keys[1], &[Entry::new("margin", orange, Mark::Line), Entry::new("0", BLACK, Mark::Dashed)])?;
    root.present()?;
    Ok(())
}
