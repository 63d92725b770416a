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

/// Draws the distance figure.
pub(crate) fn draw<C: Canvas>(input: &Input, canvas: &C) -> DrawResult {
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
