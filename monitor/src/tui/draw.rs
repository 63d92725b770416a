//! Drawing the live view; every line fits 80 columns.

use std::collections::VecDeque;
use std::time::Duration;

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Cell, List, ListItem, Paragraph, Row, Sparkline, Table};

use super::{History, View};
use crate::attach::End;

/// Four significant figures in at most 9 characters.
pub(super) fn short(v: Option<f64>) -> String {
    match v {
        None => "-".into(),
        Some(x) if x.abs() >= 1e5 || (x != 0.0 && x.abs() < 1e-3) => format!("{x:.2e}"),
        Some(x) if x.abs() >= 100.0 => format!("{x:.1}"),
        Some(x) if x.abs() >= 10.0 => format!("{x:.2}"),
        Some(x) => format!("{x:.3}"),
    }
}

/// Scales a history to sparkline bars (1–100 between its min and max).
fn bars(h: &VecDeque<f64>) -> Vec<u64> {
    let (lo, hi) =
        h.iter().filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    h.iter().map(|&v| if v.is_finite() && hi > lo { (1.0 + 99.0 * (v - lo) / (hi - lo)) as u64 } else { 1 }).collect()
}

/// `s` in at most `room` characters (at least one): cut with "…".
fn fit(s: &str, room: usize) -> String {
    if s.chars().count() <= room {
        return s.to_owned();
    }
    let keep = room.max(1) - 1;
    s.chars().take(keep).chain(std::iter::once('…')).collect()
}

/// The header: verdict first (never cut), then the scenario's name (cut to
/// what the figures leave of the width), the tick; the run minima
/// since the first tick seen; the key hints in the top border.
fn header(frame: &mut Frame<'_>, v: &View, area: Rect) {
    let sum = &v.summary;
    let figures = format!(
        "tick {} t {:.3} s │ {:.0} ticks/s │ rt {:.0} µs │ lost {}",
        v.tick, v.t, v.rate_hz, v.round_trip_us, v.lost
    );
    let inner = usize::from(area.width.saturating_sub(2));
    let room = inner.saturating_sub(v.verdict().chars().count() + figures.chars().count() + 6);
    let line1 = format!("{} │ {} │ {figures}", v.verdict(), fit(&v.scenario, room));
    let since = sum.first_tick.map_or_else(|| "-".into(), |t| t.to_string());
    let undefined = match sum.certificate_undefined_ticks {
        0 => String::new(),
        n => format!(" (undefined at {n})"),
    };
    let line2 = format!(
        "min since tick {since}: d {} obst {} c {} margin {}{undefined}",
        short(sum.min_agent_distance),
        short(sum.min_obstacle_distance),
        short(sum.min_c),
        short(sum.min_certificate_margin),
    );
    let hint = match v.ended {
        None => " q: detach  ↑↓: scroll ".to_string(),
        Some(End::RunEnded) => " run ended: press any key ".to_string(),
        Some(End::WorldGone) => " world gone: press any key ".to_string(),
        Some(End::Interrupted) => " interrupted ".to_string(),
    };
    let alarm = if v.verdict() == "SAFE" { Color::Green } else { Color::Red };
    let near =
        if sum.beyond.near_assumption1.ticks > 0 { Style::default().fg(Color::Yellow) } else { Style::default() };
    let block = Block::default()
        .borders(Borders::ALL)
        .title("safeswarm monitor")
        .title_top(Line::from(hint).right_aligned().style(Style::default().add_modifier(Modifier::BOLD)))
        .title_bottom(Line::from(v.near_line()).style(near));
    let text = vec![Line::styled(line1, Style::default().fg(alarm).add_modifier(Modifier::BOLD)), Line::from(line2)];
    frame.render_widget(Paragraph::new(text).block(block), area);
}

/// Sparklines of this tick's figures, labelled "now".
fn sparklines(frame: &mut Frame<'_>, v: &View, h: &History, area: Rect) {
    let cols = Layout::horizontal([Constraint::Ratio(1, 3); 3]).split(area);
    let titles = [
        format!("d now {} obst {}", short(v.now_d_agents), short(v.now_d_obstacles)),
        format!("ln H now {}", short(v.now_ln_h)),
        format!("margin now {}", short(v.now_margin)),
    ];
    for ((c, h), t) in cols.iter().zip([&h.min_d, &h.ln_h, &h.margin]).zip(titles) {
        let data = bars(h);
        frame
            .render_widget(Sparkline::default().block(Block::default().borders(Borders::ALL).title(t)).data(&data), *c);
    }
}

/// The agents, worst first, from row `scroll`; returns the clamped scroll.
fn agents(frame: &mut Frame<'_>, v: &View, area: Rect, scroll: usize) -> usize {
    let n = v.agents.len();
    let visible = usize::from(area.height.saturating_sub(3)).max(1);
    let scroll = scroll.min(n.saturating_sub(visible));
    let shown = &v.agents[scroll..n.min(scroll + visible)];
    let rows = shown.iter().map(|a| {
        let style = if a.alarm {
            Style::default().fg(Color::Red).add_modifier(Modifier::BOLD)
        } else if a.near_now {
            Style::default().fg(Color::Yellow)
        } else {
            Style::default()
        };
        Row::new(vec![
            Cell::from(a.id.to_string()),
            Cell::from(format!("{:.4}", a.c)),
            Cell::from(format!("{:.4}", a.h0)),
            Cell::from(format!("{:.3e}", a.barrier)),
            Cell::from(if a.min_d.is_finite() { format!("{:.4}", a.min_d) } else { "none < R".into() }),
            Cell::from(format!("{:.4}", a.delta_norm)),
            Cell::from(if a.active { "active" } else { "-" }),
            Cell::from(a.misses.to_string()),
            Cell::from(a.state),
            Cell::from(a.near_mark()),
        ])
        .style(style)
    });
    let widths = [5, 8, 8, 10, 9, 8, 6, 6, 5, 4].map(Constraint::Length);
    let more = if shown.len() < n { "  ↑↓: scroll" } else { "" };
    let title =
        format!("agents, worst first: {}–{} of {n}{more}  A1: near Assumption 1", scroll + 1, scroll + shown.len());
    let table = Table::new(rows, widths)
        .header(
            Row::new(vec!["agent", "c_i", "h⁰_i", "B_i", "closest d", "‖δ_i‖", "safety", "misses", "state", "A1"])
                .style(Style::default().add_modifier(Modifier::BOLD)),
        )
        .block(Block::default().borders(Borders::ALL).title(title));
    frame.render_widget(table, area);
    scroll
}

/// The latest violations and faults.
fn events(frame: &mut Frame<'_>, v: &View, area: Rect) {
    let sum = &v.summary;
    let items: Vec<ListItem<'_>> = sum
        .violations
        .iter()
        .chain(&sum.faults)
        .rev()
        .take(usize::from(area.height.saturating_sub(2)))
        .map(|e| ListItem::new(format!("tick {} t={:.3} {} {:?}: {}", e.tick, e.t, e.kind, e.agents, e.detail)))
        .collect();
    let title = format!(
        "violations: {} safety, {} certificate, {} Assumption 1; {} faults",
        sum.safety_violations,
        sum.certificate_violations,
        sum.assumption1_violations,
        sum.faults.len()
    );
    frame.render_widget(List::new(items).block(Block::default().borders(Borders::ALL).title(title)), area);
}

/// Draws the view; returns the agent table's scroll offset, clamped.
pub fn draw(frame: &mut Frame<'_>, v: &View, h: &History, scroll: usize) -> usize {
    let tall = frame.area().height >= 32;
    let rows = Layout::vertical([
        Constraint::Length(4),
        Constraint::Length(5),
        Constraint::Min(4),
        Constraint::Length(if tall { 8 } else { 4 }),
    ])
    .split(frame.area());
    header(frame, v, rows[0]);
    sparklines(frame, v, h, rows[1]);
    let scroll = agents(frame, v, rows[2], scroll);
    events(frame, v, rows[3]);
    scroll
}

/// The screen while no world runs the run yet.
pub fn draw_waiting(frame: &mut Frame<'_>, run: &str, wait: Duration) {
    let text = vec![
        Line::from(format!("waiting for run {run:?} (up to {} s)", wait.as_secs_f64())),
        Line::from(""),
        Line::from(format!("start it with: world run SCENARIO --run-name {run}")),
        Line::from(""),
        Line::from("q or Ctrl-C: stop"),
    ];
    let block = Block::default().borders(Borders::ALL).title("safeswarm monitor");
    frame.render_widget(Paragraph::new(text).block(block), frame.area());
}
