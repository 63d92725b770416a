//! `trajectories.png`: x–y snapshots of all agents (Figs. 2, 4).

use plotters::prelude::*;

use super::meta::Meta;
use super::series::{MAX_POINTS, finite_range, padded, stride_indices};
use super::style::{self, Area, Chart, Res};
use super::typeset::Canvas;
use super::{DrawResult, Input};

type Pt = (f64, f64);
/// Axis box `(x range, y range)`.
type Bbox = (Pt, Pt);

const PANEL_W: u32 = 700;
const HEADER_H: u32 = 90;
/// Colour of the safe-disc outline.
const DISC: RGBColor = RGBColor(60, 60, 60);

/// Frame indices of the snapshots: last frame at or before each time.
fn snapshots(input: &Input, t: &[f64]) -> Vec<usize> {
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let times = match &input.options.snapshot_times {
        Some(v) if !v.is_empty() => v.clone(),
        _ => (0..4).map(|k| t0 + (t1 - t0) * k as f64 / 3.0).collect(),
    };
    times.iter().map(|&s| t.partition_point(|&ti| ti <= s + 1e-9).saturating_sub(1)).collect()
}

/// Polyline approximation of a circle.
fn circle((cx, cy): Pt, r: f64) -> Vec<Pt> {
    (0..=72)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / 72.0;
            (cx + r * a.cos(), cy + r * a.sin())
        })
        .collect()
}

/// Splits a polyline into the runs of finite points inside `bbox`.
fn clip(points: impl IntoIterator<Item = Pt>, ((x0, x1), (y0, y1)): Bbox) -> Vec<Vec<Pt>> {
    let mut out = vec![Vec::new()];
    for (x, y) in points {
        if x.is_finite() && y.is_finite() && (x0..=x1).contains(&x) && (y0..=y1).contains(&y) {
            if let Some(s) = out.last_mut() {
                s.push((x, y));
            }
        } else if out.last().is_some_and(|s| !s.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|s| s.len() > 1);
    out
}

/// Bounding box of every agent position, obstacle (± r) and safe disc.
fn data_box(input: &Input) -> Bbox {
    let m = input.meta;
    let agents = input.rec.frames.iter().flat_map(|f| f.pos.iter().map(|p| (p[0], p[1])));
    let obst = m
        .obstacles
        .iter()
        .flat_map(|o| o.track.iter())
        .flat_map(|(_, p)| [(p[0] - m.r, p[1] - m.r), (p[0] + m.r, p[1] + m.r)]);
    let discs = m.discs.iter().flat_map(|&(c, r)| [(c[0] - r, c[1] - r), (c[0] + r, c[1] + r)]);
    let pts: Vec<Pt> = agents.chain(obst).chain(discs).collect();
    let xs = finite_range(pts.iter().map(|p| p.0)).unwrap_or((-1.0, 1.0));
    let ys = finite_range(pts.iter().map(|p| p.1)).unwrap_or((-1.0, 1.0));
    (padded(xs), padded(ys))
}

/// Grows the shorter side of `bbox` so that `w`×`h` pixels show it at equal scale.
fn equal_scale(((x0, x1), (y0, y1)): Bbox, (w, h): (u32, u32)) -> Bbox {
    let (dx, dy) = (x1 - x0, y1 - y0);
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    if dx / w > dy / h {
        let grow = (dx * h / w - dy) / 2.0;
        ((x0, x1), (y0 - grow, y1 + grow))
    } else {
        let grow = (dy * w / h - dx) / 2.0;
        ((x0 - grow, x1 + grow), (y0, y1))
    }
}

/// Draws the figure title and a one-line key of the symbols.
fn header<DB: style::Backend>(area: &Area<DB>, title: &str, m: &Meta, r_circles: bool) -> Res<()> {
    area.draw(&Text::new(title.to_string(), (20, 12), style::font(28)))?;
    let mut key = "● agent now, line: its path".to_string();
    if r_circles {
        key += &format!(";  faint circle: sensing radius R = {} m", m.big_r);
    }
    if !m.obstacles.is_empty() {
        key += &format!(";  grey disc: obstacle, radius r = {} m", m.r);
    }
    if !m.discs.is_empty() {
        key += ";  dashed: safe disc";
    }
    if !m.edges.is_empty() {
        key += ";  grey line: E(0) link";
    }
    area.draw(&Text::new(key, (20, 55), style::font(18)))?;
    Ok(())
}

/// The panels' grid for `n` snapshots: rows, columns, the figure's size
/// [px] and the data's box.
fn layout(input: &Input, n: usize) -> (usize, usize, (u32, u32), Bbox) {
    let cols = (n as f64).sqrt().ceil().max(1.0) as usize;
    let rows = n.div_ceil(cols);
    let bbox = data_box(input);
    let aspect = ((bbox.1.1 - bbox.1.0) / (bbox.0.1 - bbox.0.0)).clamp(0.5, 1.3);
    let panel_h = (f64::from(PANEL_W - 100) * aspect) as u32 + 110;
    (rows, cols, (PANEL_W * cols as u32, HEADER_H + panel_h * rows as u32), bbox)
}

/// Draws the trajectory figure: the title and key, then one panel per snapshot.
pub(crate) fn draw<C: Canvas>(input: &Input, canvas: &C) -> DrawResult {
    let m = input.meta;
    let t = input.rec.times();
    let snaps = snapshots(input, &t);
    let (rows, cols, size, bbox) = layout(input, snaps.len());
    let root = canvas.open(size).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(HEADER_H);
    let proj = if m.dim == 3 { ", x–y projection" } else { "" };
    let title = format!("Trajectories (scenario \"{}\"{proj})", m.scenario);
    header(&top, &title, m, input.options.r_circles)?;
    for (panel, &idx) in body.split_evenly((rows, cols)).iter().zip(&snaps) {
        draw_panel(panel, input, idx, bbox)?;
    }
    root.present()?;
    Ok(())
}

/// One snapshot at frame `idx`, at equal scale on the data's box: the
/// safe discs and the obstacles' trails, the agents' paths, the links and
/// sensing circles, then the obstacles and agents where they are.
fn draw_panel<DB: style::Backend>(panel: &Area<DB>, input: &Input, idx: usize, bbox: Bbox) -> Res<()> {
    let (m, frames) = (input.meta, &input.rec.frames);
    let tm = frames[idx].t;
    let panel = panel.titled(&format!("t = {tm:.2} s"), style::font(24))?;
    let build = |b: Bbox| {
        ChartBuilder::on(&panel)
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(b.0.0..b.0.1, b.1.0..b.1.1)
    };
    let dims = build(bbox)?.plotting_area().dim_in_pixel();
    let bb = equal_scale(bbox, dims);
    let mut chart = build(bb)?;
    style::mesh(&mut chart, "x [m]", "y [m]")?;
    for &(c, r) in &m.discs {
        path(&mut chart, bb, circle((c[0], c[1]), r), DISC.stroke_width(2), true)?;
    }
    for o in &m.obstacles {
        let mut trail: Vec<Pt> = o.track.iter().filter(|(ts, _)| *ts < tm).map(|(_, p)| (p[0], p[1])).collect();
        let p = o.at(tm);
        trail.push((p[0], p[1]));
        path(&mut chart, bb, trail, RGBColor(170, 170, 170).stroke_width(1), false)?;
    }
    let now: Vec<Pt> = frames[idx].pos.iter().map(|p| (p[0], p[1])).collect();
    agent_paths(&mut chart, bb, input, idx, &now)?;
    bodies(&mut chart, m, tm, &now)
}

/// The part of a polyline inside `bb`, solid or dashed.
fn path<DB: style::Backend>(chart: &mut Chart<'_, DB>, bb: Bbox, pts: Vec<Pt>, s: ShapeStyle, dashed: bool) -> Res<()> {
    for seg in clip(pts, bb) {
        if dashed {
            chart.draw_series(DashedLineSeries::new(seg, 10, 6, s))?;
        } else {
            style::polyline(chart, &seg, s)?;
        }
    }
    Ok(())
}

/// Each agent's path up to frame `idx`, the links between the agents
/// `now`, and (when asked) their sensing circles of radius R.
fn agent_paths<DB: style::Backend>(
    chart: &mut Chart<'_, DB>,
    bb: Bbox,
    input: &Input,
    idx: usize,
    now: &[Pt],
) -> Res<()> {
    let (m, frames) = (input.meta, &input.rec.frames);
    let idxs = stride_indices(idx, MAX_POINTS);
    for a in 0..m.n_agents {
        let pts = idxs.iter().map(|&i| (frames[i].pos[a][0], frames[i].pos[a][1]));
        path(chart, bb, pts.collect(), style::agent_color(a).stroke_width(2), false)?;
    }
    for &[i, j] in &m.edges {
        path(chart, bb, vec![now[i], now[j]], BLACK.mix(0.5).stroke_width(2), false)?;
    }
    if input.options.r_circles {
        for (a, &p) in now.iter().enumerate() {
            path(chart, bb, circle(p, m.big_r), style::agent_color(a).mix(0.3).stroke_width(1), false)?;
        }
    }
    Ok(())
}

/// The obstacles at `tm` (grey discs of radius r) and the agents `now`
/// (dots with their ids).
fn bodies<DB: style::Backend>(chart: &mut Chart<'_, DB>, m: &Meta, tm: f64, now: &[Pt]) -> Res<()> {
    for o in &m.obstacles {
        let p = o.at(tm);
        let disc: Vec<Pt> = circle((p[0], p[1]), m.r);
        chart.draw_series([Polygon::new(disc, RGBColor(200, 200, 200).filled())])?;
        chart.draw_series([Circle::new((p[0], p[1]), 4, RGBColor(90, 90, 90).filled())])?;
    }
    for (a, &p) in now.iter().enumerate() {
        if p.0.is_finite() && p.1.is_finite() {
            let color = style::agent_color(a);
            chart.draw_series([Circle::new(p, 6, color.filled())])?;
            let label = Text::new(a.to_string(), (8, -22), style::font(17).color(&color));
            chart.draw_series([EmptyElement::at(p) + label])?;
        }
    }
    Ok(())
}
