//! The live view (`monitor` on a terminal): a table per agent, the global
//! figures with sparklines, the tick rate and latency, and the violations.
//! `q`, Esc or Ctrl-C detaches (the run goes on).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Modifier, Style};
use ratatui::widgets::{Block, Borders, Cell, List, ListItem, Paragraph, Row, Sparkline, Table};
use ratatui::{DefaultTerminal, Frame};
use safeswarm_interfaces::messages::flags;

use crate::Summary;
use crate::attach::{Display, End, Snapshot};

/// Redraw interval.
pub const REDRAW: Duration = Duration::from_millis(100);
/// Points kept per sparkline.
pub const HISTORY: usize = 240;

/// The live terminal view.
pub struct Tui {
    terminal: DefaultTerminal,
    last: Option<Instant>,
    min_d: VecDeque<f64>,
    ln_h: VecDeque<f64>,
    margin: VecDeque<f64>,
    quit: bool,
}

impl std::fmt::Debug for Tui {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tui").field("quit", &self.quit).finish_non_exhaustive()
    }
}

impl Tui {
    /// Takes over the terminal (restored on `finish` and on drop).
    ///
    /// # Errors
    /// The terminal cannot be put in raw mode.
    pub fn new() -> std::io::Result<Self> {
        let terminal = ratatui::try_init()?;
        Ok(Self {
            terminal,
            last: None,
            min_d: VecDeque::with_capacity(HISTORY),
            ln_h: VecDeque::with_capacity(HISTORY),
            margin: VecDeque::with_capacity(HISTORY),
            quit: false,
        })
    }

    fn poll_keys(&mut self) {
        while let Ok(true) = event::poll(Duration::ZERO) {
            if let Ok(Event::Key(k)) = event::read()
                && k.kind == KeyEventKind::Press
                && (matches!(k.code, KeyCode::Char('q') | KeyCode::Esc)
                    || (k.code == KeyCode::Char('c') && k.modifiers.contains(KeyModifiers::CONTROL)))
            {
                self.quit = true;
            }
        }
    }
}

fn push(h: &mut VecDeque<f64>, v: f64) {
    if h.len() == HISTORY {
        h.pop_front();
    }
    h.push_back(v);
}

/// Scales a history to sparkline bars (0–100 between its min and max).
fn bars(h: &VecDeque<f64>) -> Vec<u64> {
    let (lo, hi) =
        h.iter().filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    h.iter().map(|&v| if v.is_finite() && hi > lo { (1.0 + 99.0 * (v - lo) / (hi - lo)) as u64 } else { 1 }).collect()
}

fn f(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.4}"))
}

fn draw(frame: &mut Frame<'_>, s: &Snapshot<'_>, hist: [&VecDeque<f64>; 3]) {
    let sum = s.summary;
    let rows =
        Layout::vertical([Constraint::Length(3), Constraint::Length(5), Constraint::Min(6), Constraint::Length(8)])
            .split(frame.area());
    let verdict = if sum.violated() { "VIOLATED" } else { "safe" };
    let header = format!(
        " {} | tick {} t = {:.3} s | {:.0} ticks/s | round trip {:.0} µs | lost {} | {}   (q: detach)",
        s.scenario.name, s.tick, s.t, s.rate_hz, s.round_trip_us, s.lost, verdict
    );
    frame.render_widget(
        Paragraph::new(header).block(Block::default().borders(Borders::ALL).title("safeswarm monitor")),
        rows[0],
    );

    let cols = Layout::horizontal([Constraint::Ratio(1, 3); 3]).split(rows[1]);
    let titles = [
        format!(
            "min d now {:.4} (run {}; r = {})",
            s.record.min_agent_distance.min(s.record.min_obstacle_distance),
            f(sum.min_agent_distance.into_iter().chain(sum.min_obstacle_distance).reduce(f64::min)),
            s.scenario.system.params.r
        ),
        format!("ln H {} (min {})", f(s.record.ln_h), f(sum.min_ln_h)),
        format!("margin {} (min {})", f(s.record.margin), f(sum.min_certificate_margin)),
    ];
    for ((c, h), t) in cols.iter().zip(hist).zip(titles) {
        let data = bars(h);
        frame
            .render_widget(Sparkline::default().block(Block::default().borders(Borders::ALL).title(t)).data(&data), *c);
    }

    let n = s.record.agents.len();
    let table_rows = (0..n).map(|i| {
        let a = &s.record.agents[i];
        let fl = s.flags.get(i).copied().unwrap_or(0);
        let state = if fl & flags::DEAD != 0 {
            "DEAD"
        } else if fl & flags::FAULT != 0 {
            "FAULT"
        } else if fl & flags::MISSED != 0 {
            "late"
        } else {
            "ok"
        };
        let style = if a.c <= 0.0 || a.min_d <= s.scenario.system.params.r || fl & flags::FAULT != 0 {
            Style::default().fg(Color::Red).add_modifier(Modifier::BOLD)
        } else {
            Style::default()
        };
        Row::new(vec![
            Cell::from(i.to_string()),
            Cell::from(format!("{:.4}", a.c)),
            Cell::from(format!("{:.4}", a.h0)),
            Cell::from(format!("{:.4e}", a.barrier)),
            Cell::from(if a.min_d.is_finite() { format!("{:.4}", a.min_d) } else { "none < R".into() }),
            Cell::from(format!("{:.4}", a.delta_norm)),
            Cell::from(if a.active { "active" } else { "-" }),
            Cell::from(s.misses.get(i).copied().unwrap_or(0).to_string()),
            Cell::from(state),
        ])
        .style(style)
    });
    let widths = [
        Constraint::Length(5),
        Constraint::Length(9),
        Constraint::Length(9),
        Constraint::Length(11),
        Constraint::Length(10),
        Constraint::Length(9),
        Constraint::Length(7),
        Constraint::Length(7),
        Constraint::Length(6),
    ];
    let table = Table::new(table_rows, widths)
        .header(
            Row::new(vec!["agent", "c_i", "h⁰_i", "B_i", "closest d", "‖δ_i‖", "safety", "misses", "state"])
                .style(Style::default().add_modifier(Modifier::BOLD)),
        )
        .block(Block::default().borders(Borders::ALL).title("agents"));
    frame.render_widget(table, rows[2]);

    let items: Vec<ListItem<'_>> = sum
        .violations
        .iter()
        .chain(&sum.faults)
        .rev()
        .take(6)
        .map(|e| ListItem::new(format!("tick {} t={:.3} {} {:?}: {}", e.tick, e.t, e.kind, e.agents, e.detail)))
        .collect();
    let title = format!(
        "violations: {} safety, {} certificate, {} Assumption 1; {} faults",
        sum.safety_violations,
        sum.certificate_violations,
        sum.assumption1_violations,
        sum.faults.len()
    );
    frame.render_widget(List::new(items).block(Block::default().borders(Borders::ALL).title(title)), rows[3]);
}

impl Display for Tui {
    fn tick(&mut self, s: &Snapshot<'_>) {
        let now = Instant::now();
        if self.last.is_some_and(|l| now.duration_since(l) < REDRAW) {
            return;
        }
        self.last = Some(now);
        push(&mut self.min_d, s.record.min_agent_distance.min(s.record.min_obstacle_distance));
        push(&mut self.ln_h, s.record.ln_h.unwrap_or(f64::NAN));
        push(&mut self.margin, s.record.margin.unwrap_or(f64::NAN));
        let hist = [&self.min_d, &self.ln_h, &self.margin];
        let _ = self.terminal.draw(|fr| draw(fr, s, hist));
        self.poll_keys();
    }

    fn wants_stop(&mut self) -> bool {
        self.poll_keys();
        self.quit
    }

    fn finish(&mut self, end: End, summary: &Summary) {
        ratatui::restore();
        crate::headless::Headless::new().finish(end, summary);
    }
}

impl Drop for Tui {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

#[cfg(test)]
mod tests {
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;
    use safeswarm_control::Vec3;
    use safeswarm_interfaces::Scenario;

    use super::*;
    use crate::Verifier;
    use crate::verify::Frame as TruthFrame;

    fn swap() -> Scenario {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml");
        Scenario::load(&path).expect("the swap loads")
    }

    /// Renders one snapshot of the swap at its initial state, agent
    /// `collide` (if any) moved onto its neighbour; returns the buffer.
    fn render(collide: Option<usize>, flags_of: &[u32], misses: &[u32]) -> ratatui::buffer::Buffer {
        let sc = swap();
        let mut agents = sc.initial.clone();
        if let Some(i) = collide {
            agents[i].p = agents[i + 1].p + Vec3::new(0.05, 0.0, 0.0);
        }
        let obstacles: Vec<_> = sc.obstacle_states(0.0).collect();
        let zeros = vec![Vec3::zeros(); agents.len()];
        let mut v = Verifier::new(&sc);
        let frame = TruthFrame {
            tick: 7,
            t: 0.007,
            agents: &agents,
            obstacles: &obstacles,
            leader: None,
            controls: &zeros,
            nominal: &zeros,
            outputs: None,
        };
        let record = v.observe(&frame).clone();
        let active = vec![0; agents.len()];
        let snap = Snapshot {
            scenario: &sc,
            tick: 7,
            t: 0.007,
            record: &record,
            flags: flags_of,
            misses,
            active: &active,
            round_trip_us: 123.0,
            rate_hz: 999.0,
            lost: 2,
            summary: v.current(),
        };
        let hist: VecDeque<f64> = (0..50).map(f64::from).collect();
        let mut term = Terminal::new(TestBackend::new(140, 40)).expect("test terminal");
        term.draw(|fr| draw(fr, &snap, [&hist, &hist, &hist])).expect("draws");
        term.backend().buffer().clone()
    }

    fn lines(b: &ratatui::buffer::Buffer) -> Vec<String> {
        let w = b.area.width as usize;
        b.content.chunks(w).map(|row| row.iter().map(ratatui::buffer::Cell::symbol).collect()).collect()
    }

    /// The table row of agent i.
    fn agent_row(lines: &[String], i: usize) -> (usize, String) {
        let header = lines.iter().position(|l| l.contains("closest d")).expect("the agents table");
        (header + 1 + i, lines[header + 1 + i].clone())
    }

    #[test]
    fn a_safe_tick_shows_every_agent_and_the_global_figures() {
        let misses = [0, 0, 5, 0, 0, 0, 0, 0];
        let fl = [0, 0, flags::MISSED, 0, 0, flags::FAULT | flags::DEAD, 0, 0];
        let b = render(None, &fl, &misses);
        let l = lines(&b);
        let text = l.join("\n");
        assert!(l[1].contains("swap") && l[1].contains("tick 7") && l[1].contains("999 ticks/s"), "{}", l[1]);
        assert!(l[1].contains("round trip 123 µs") && l[1].contains("lost 2") && l[1].contains("safe"), "{}", l[1]);
        for h in ["c_i", "h⁰_i", "B_i", "closest d", "‖δ_i‖", "safety", "misses", "state"] {
            assert!(text.contains(h), "column {h} missing:\n{text}");
        }
        assert!(text.contains("ln H") && text.contains("margin") && text.contains("min d now"), "{text}");
        for i in 0..8 {
            let (_, row) = agent_row(&l, i);
            assert!(row.trim_start_matches('│').trim_start().starts_with(&i.to_string()), "row {i}: {row}");
        }
        assert!(agent_row(&l, 2).1.contains("late") && agent_row(&l, 2).1.contains(" 5 "), "{}", agent_row(&l, 2).1);
        assert!(agent_row(&l, 5).1.contains("DEAD"));
        assert!(agent_row(&l, 0).1.contains("ok"));
        assert!(text.contains("violations: 0 safety, 0 certificate"), "{text}");
    }

    #[test]
    fn a_collision_is_red_and_listed() {
        let b = render(Some(3), &[0; 8], &[0; 8]);
        let l = lines(&b);
        let text = l.join("\n");
        assert!(l[1].contains("VIOLATED"), "{}", l[1]);
        assert!(text.contains("collision"), "the violation is listed:\n{text}");
        let (y, _) = agent_row(&l, 3);
        let x = l[y].chars().position(|c| c == '3').expect("agent 3's id") as u16;
        assert_eq!(b[(x, y as u16)].fg, Color::Red, "agent 3's row is red");
        let (y0, row0) = agent_row(&l, 0);
        let x0 = row0.chars().position(|c| c == '0').expect("agent 0's id") as u16;
        assert_ne!(b[(x0, y0 as u16)].fg, Color::Red, "a safe agent's row is not");
    }
}
