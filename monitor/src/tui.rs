//! The live view (`monitor` on a terminal): the verdict and key hints, the
//! run minima (counted from the first tick seen), sparklines of this tick's
//! figures, one row per agent (worst first, scrolled with ↑/↓ when the
//! terminal is short), and the latest violations. It fits 80×24. `q`, Esc or
//! Ctrl-C detaches (the run goes on); when the run ends, the final view stays
//! until a key is pressed, then a short report is printed.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use ratatui::DefaultTerminal;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};

use crate::attach::{Display, End, Snapshot};
use crate::headless::final_report;
use safeswarm_verify::Summary;

mod draw;
mod view;

pub use draw::{draw, draw_waiting};
pub use view::{AgentRow, View};

/// Redraw interval.
pub const REDRAW: Duration = Duration::from_millis(100);
/// Points kept per sparkline.
pub const HISTORY: usize = 240;

/// The sparklines' histories: closest distance, ln H, certificate margin.
#[derive(Debug, Default)]
pub struct History {
    /// Closest distance now [m].
    pub min_d: VecDeque<f64>,
    /// ln H now.
    pub ln_h: VecDeque<f64>,
    /// d(ln H)/dt + κN now.
    pub margin: VecDeque<f64>,
}

impl History {
    fn push(&mut self, v: &View) {
        for (h, x) in [(&mut self.min_d, v.now_d), (&mut self.ln_h, v.now_ln_h), (&mut self.margin, v.now_margin)] {
            if h.len() == HISTORY {
                h.pop_front();
            }
            h.push_back(x.unwrap_or(f64::NAN));
        }
    }
}

/// The live terminal view.
pub struct Tui {
    terminal: DefaultTerminal,
    last: Option<Instant>,
    history: History,
    view: Option<View>,
    scroll: usize,
    quit: bool,
    /// The terminal was given back: restoring it again would leave the
    /// alternate screen a second time, which moves the cursor back to where
    /// the view started, so what was printed since (the report) is overwritten.
    restored: bool,
}

impl std::fmt::Debug for Tui {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tui").field("quit", &self.quit).field("scroll", &self.scroll).finish_non_exhaustive()
    }
}

/// What a key does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Key {
    Quit,
    Scroll(isize),
    Other,
}

fn key_of(code: KeyCode, modifiers: KeyModifiers) -> Key {
    match code {
        KeyCode::Char('q') | KeyCode::Esc => Key::Quit,
        KeyCode::Char('c') if modifiers.contains(KeyModifiers::CONTROL) => Key::Quit,
        KeyCode::Up | KeyCode::Char('k') => Key::Scroll(-1),
        KeyCode::Down | KeyCode::Char('j') => Key::Scroll(1),
        KeyCode::PageUp => Key::Scroll(-10),
        KeyCode::PageDown => Key::Scroll(10),
        _ => Key::Other,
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
            history: History::default(),
            view: None,
            scroll: 0,
            quit: false,
            restored: false,
        })
    }

    fn poll_keys(&mut self) {
        while let Ok(true) = event::poll(Duration::ZERO) {
            if let Ok(Event::Key(k)) = event::read()
                && k.kind == KeyEventKind::Press
            {
                match key_of(k.code, k.modifiers) {
                    Key::Quit => self.quit = true,
                    Key::Scroll(d) => self.scroll = self.scroll.saturating_add_signed(d),
                    Key::Other => {}
                }
            }
        }
    }

    fn redraw(&mut self) {
        if let Some(v) = &self.view {
            let (h, scroll) = (&self.history, &mut self.scroll);
            let _ = self.terminal.draw(|fr| *scroll = draw(fr, v, h, *scroll));
        }
    }

    /// Gives the terminal back, once.
    fn restore(&mut self) {
        if !self.restored {
            self.restored = true;
            ratatui::restore();
        }
    }

    /// Blocks until a key is pressed (or the terminal's input is gone).
    fn wait_for_key() {
        loop {
            match event::read() {
                Ok(Event::Key(k)) if k.kind == KeyEventKind::Press => return,
                Ok(_) => {}
                Err(_) => return,
            }
        }
    }
}

/// Whether a sample is drawn: at most one every [`REDRAW`], except the run's
/// last tick, so that the final view of a run that ends on time shows the
/// tick it ended at rather than one up to [`REDRAW`] before.
fn due(last_draw: Option<Instant>, now: Instant, last_tick: bool) -> bool {
    last_tick || last_draw.is_none_or(|l| now.duration_since(l) >= REDRAW)
}

impl Display for Tui {
    fn waiting(&mut self, run: &str, wait: Duration) {
        let _ = self.terminal.draw(|fr| draw_waiting(fr, run, wait));
    }

    fn tick(&mut self, s: &Snapshot<'_>) {
        let now = Instant::now();
        let last_tick = s.tick >= s.scenario.ticks();
        if !due(self.last, now, last_tick) {
            return;
        }
        self.last = Some(now);
        let v = View::of(s);
        self.history.push(&v);
        self.view = Some(v);
        self.redraw();
        self.poll_keys();
    }

    fn wants_stop(&mut self) -> bool {
        self.poll_keys();
        self.quit
    }

    fn finish(&mut self, end: End, summary: &Summary) {
        if end != End::Interrupted
            && let Some(v) = self.view.as_mut()
        {
            v.end(end, summary);
            self.redraw();
            Self::wait_for_key();
        }
        self.restore();
        eprintln!("{}", final_report(end, summary));
    }
}

impl Drop for Tui {
    fn drop(&mut self) {
        self.restore();
    }
}

#[cfg(test)]
mod tests;
