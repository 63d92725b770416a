//! `distances.png`: d_ij(t) for agent–agent and agent–obstacle pairs (Figs. 1, 3).

use plotters::prelude::*;

use super::meta::Meta;
use super::series::{MAX_POINTS, decimate, dist, finite_range, padded};
use super::style::{self, Entry, Mark, SIZE};
use super::time_charts::time_range;
use super::typeset::Canvas;
use super::{DrawResult, Input};

/// The partner of agent `i` in a distance pair.
#[derive(Clone, Copy)]
enum Other {
    Agent(usize),
    Obstacle(usize),
}

/// Most pairs drawn one curve each: what 1024 agents and 64 obstacles make
/// (589 312). A recording of more agents without links (an in-process run
/// holds up to 1 000 000) gets one curve instead, the closest distance of
/// any agent ([`closest`]): all pairs would be O(N²) to list and draw.
const MAX_PAIRS: usize = 1024 * 1023 / 2 + 1024 * 64;

/// How many pairs [`pairs`] would list.
fn pair_count(input: &Input) -> usize {
    let m = input.meta;
    if !m.edges.is_empty() {
        return m.edges.len();
    }
    let n = m.n_agents;
    n.saturating_mul(n.saturating_sub(1)) / 2 + n.saturating_mul(m.obstacles.len())
}

/// Pairs to plot: the E(0) links if any, else all agent–agent and agent–obstacle pairs.
fn pairs(input: &Input) -> Vec<(usize, Other)> {
    let m = input.meta;
    if !m.edges.is_empty() {
        return m.edges.iter().map(|&[i, j]| (i, Other::Agent(j))).collect();
    }
    let n = m.n_agents;
    let agents = (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, Other::Agent(j))));
    let obstacles = (0..n).flat_map(|i| (0..m.obstacles.len()).map(move |k| (i, Other::Obstacle(k))));
    agents.chain(obstacles).collect()
}

fn label(&(i, other): &(usize, Other)) -> String {
    match other {
        Other::Agent(j) => format!("agent {i}–agent {j}"),
        Other::Obstacle(k) => format!("agent {i}–obstacle {k}"),
    }
}

/// The smallest finite distance of any pair: its value [m], the pair's
/// index and the time [s].
type Min = Option<(f64, usize, f64)>;

/// d of `pair` at frame `i` [m].
fn distance(input: &Input, i: usize, (a, other): (usize, Other)) -> f64 {
    let f = &input.rec.frames[i];
    match other {
        Other::Agent(j) => dist(f.pos[a], f.pos[j]),
        Other::Obstacle(k) => dist(f.pos[a], input.meta.obstacles[k].at(f.t)),
    }
}

/// The smallest finite distance over every pair and frame, and the largest [m].
fn extremes(input: &Input, pairs: &[(usize, Other)], t: &[f64]) -> (Min, f64) {
    let mut min: Min = None;
    let mut max = f64::NEG_INFINITY;
    for (p, &pair) in pairs.iter().enumerate() {
        for (i, &ti) in t.iter().enumerate() {
            let v = distance(input, i, pair);
            if v.is_finite() {
                max = max.max(v);
                if min.is_none_or(|(m, _, _)| v < m) {
                    min = Some((v, p, ti));
                }
            }
        }
    }
    (min, max)
}

/// The figure's title: the minimum, where and when.
fn title(min: Min, linked: bool, pairs: &[(usize, Other)]) -> String {
    match min {
        Some((v, p, tm)) => format!(
            "Distances d_{{ij}}(t){}: min {v:.4} m ({}, t = {tm:.2} s)",
            if linked { " on E(0)" } else { "" },
            label(&pairs[p])
        ),
        None => "Distances d_{ij}(t): no pairs".into(),
    }
}

/// One curve per pair (a colour per pair for up to 12 links, else one per
/// kind of pair) and their legend entries.
fn curves<DB: style::Backend>(
    chart: &mut style::Chart<'_, DB>,
    input: &Input,
    pairs: &[(usize, Other)],
    t: &[f64],
    linked: bool,
) -> style::Res<Vec<Entry>> {
    let per_pair = linked && pairs.len() <= 12;
    let aa = RGBColor(31, 119, 180).mix(0.55);
    let ao = RGBColor(255, 127, 14).mix(0.55);
    let mut entries = Vec::new();
    for (p, &pair) in pairs.iter().enumerate() {
        let segs = decimate(t, |i| distance(input, i, pair), MAX_POINTS);
        let color = match pair.1 {
            _ if per_pair => style::agent_color(p).to_rgba(),
            Other::Agent(_) => aa,
            Other::Obstacle(_) => ao,
        };
        style::draw_curve(chart, &segs, color.stroke_width(if per_pair { 2 } else { 1 }))?;
        if per_pair {
            entries.push(Entry::new(format!("agents {}", label(&pair).replace("agent ", "")), color, Mark::Line));
        }
    }
    if !per_pair {
        entries.push(Entry::new("agent–agent", aa, Mark::Line));
        if !input.meta.obstacles.is_empty() && !linked {
            entries.push(Entry::new("agent–obstacle", ao, Mark::Line));
        }
    }
    Ok(entries)
}

/// The lines at r (and at R for links) and the minimum's dot, each with
/// its legend entry.
fn marks<DB: style::Backend>(
    chart: &mut style::Chart<'_, DB>,
    meta: &Meta,
    linked: bool,
    min: Min,
    entries: &mut Vec<Entry>,
) -> style::Res<()> {
    let red = RGBColor(200, 0, 0);
    style::hline(chart, meta.r, red.stroke_width(2))?;
    entries.push(Entry::new(format!("r = {} m", meta.r), red, Mark::Dashed));
    if linked {
        let green = RGBColor(70, 70, 70);
        style::hline(chart, meta.big_r, green.stroke_width(2))?;
        entries.push(Entry::new(format!("R = {} m", meta.big_r), green, Mark::Dashed));
    }
    if let Some((v, _, tm)) = min {
        chart.draw_series([Circle::new((tm, v), 7, BLACK.filled())])?;
        entries.push(Entry::new(format!("min {v:.4} m"), BLACK, Mark::Dot));
    }
    Ok(())
}

/// Frame i's closest distance of any agent to anything it sensed (the
/// smallest finite `min_d` of its rows) [m]; NaN if none is finite.
fn closest(input: &Input, i: usize) -> f64 {
    input.rec.frames[i].min_d.iter().copied().filter(|d| d.is_finite()).fold(f64::NAN, f64::min)
}

/// The figure of a recording with more pairs than [`MAX_PAIRS`]: one curve,
/// [`closest`] per frame, O(N) a frame.
fn draw_closest<C: Canvas>(input: &Input, canvas: &C) -> DrawResult {
    let t = input.rec.times();
    let mut min: Min = None;
    let mut max = f64::NEG_INFINITY;
    for (i, &ti) in t.iter().enumerate() {
        let v = closest(input, i);
        if v.is_finite() {
            max = max.max(v);
            if min.is_none_or(|(m, _, _)| v < m) {
                min = Some((v, 0, ti));
            }
        }
    }
    let y = padded(finite_range([0.0, max.max(input.meta.r)]).unwrap_or((0.0, 1.0)));
    let root = canvas.open(SIZE).into_drawing_area();
    let (main, legend) = style::with_legend(&root)?;
    let n = input.meta.n_agents;
    let title = match min {
        Some((v, _, tm)) => format!("Closest distance of any of {n} agents: min {v:.4} m (t = {tm:.2} s)"),
        None => format!("Closest distance of any of {n} agents: none recorded"),
    };
    let mut chart = style::chart(&main, &title, time_range(&t), y, "t [s]", "distance [m]")?;
    let color = RGBColor(31, 119, 180);
    style::draw_curve(&mut chart, &decimate(&t, |i| closest(input, i), MAX_POINTS), color.stroke_width(2))?;
    let mut entries = vec![Entry::new("closest distance (min_d)", color, Mark::Line)];
    marks(&mut chart, input.meta, false, min, &mut entries)?;
    style::side_legend(&legend, &entries)?;
    root.present()?;
    Ok(())
}

/// Draws the distance figure.
pub(crate) fn draw<C: Canvas>(input: &Input, canvas: &C) -> DrawResult {
    if pair_count(input) > MAX_PAIRS {
        return draw_closest(input, canvas);
    }
    let meta = input.meta;
    let t = input.rec.times();
    let pairs = pairs(input);
    let (min, max) = extremes(input, &pairs, &t);
    let linked = !meta.edges.is_empty();
    let top = if linked { max.max(meta.big_r) } else { max.max(meta.r) };
    let y = padded(finite_range([0.0, top]).unwrap_or((0.0, 1.0)));
    let root = canvas.open(SIZE).into_drawing_area();
    let (main, legend) = style::with_legend(&root)?;
    let title = title(min, linked, &pairs);
    let mut chart = style::chart(&main, &title, time_range(&t), y, "t [s]", "distance [m]")?;
    let mut entries = curves(&mut chart, input, &pairs, &t, linked)?;
    marks(&mut chart, meta, linked, min, &mut entries)?;
    style::side_legend(&legend, &entries)?;
    root.present()?;
    Ok(())
}
