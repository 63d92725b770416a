//! The live view on ratatui's TestBackend, at the 80×24 of a default terminal.

use std::collections::VecDeque;
use std::time::Duration;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::style::Color;
use safeswarm_control::Vec3;
use safeswarm_scenario::Scenario;
use safeswarm_wire::messages::flags;

use super::*;
use draw::short;
use safeswarm_verify::Frame as TruthFrame;
use safeswarm_verify::Verifier;

fn swap() -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/swap.toml");
    Scenario::load(&path).expect("the swap loads")
}

/// The view of the swap at its initial state (tick 7), agent `collide` (if
/// any) moved onto its neighbour; `outside` more ticks with one agent
/// outside the safe set (H ≤ 0) observed first.
fn view(collide: Option<usize>, flags_of: &[u32], misses: &[u32], outside: u64) -> View {
    let sc = swap();
    let obstacles: Vec<_> = sc.obstacle_states(0.0).collect();
    let zeros = vec![Vec3::zeros(); sc.initial.len()];
    let mut v = Verifier::new(&sc);
    let mut far = sc.initial.clone();
    far[0].p = Vec3::new(2.5, 0.0, 0.0);
    for k in 0..outside {
        let frame = TruthFrame {
            tick: 3 + k,
            t: 0.001 * (3 + k) as f64,
            agents: &far,
            obstacles: &obstacles,
            leader: None,
            controls: &zeros,
            nominal: &zeros,
            outputs: None,
            grid: None,
        };
        v.observe(&frame);
    }
    let mut agents = sc.initial.clone();
    if let Some(i) = collide {
        agents[i].p = agents[i + 1].p + Vec3::new(0.05, 0.0, 0.0);
    }
    let frame = TruthFrame {
        tick: 7,
        t: 0.007,
        agents: &agents,
        obstacles: &obstacles,
        leader: None,
        controls: &zeros,
        nominal: &zeros,
        outputs: None,
        grid: None,
    };
    let record = v.observe(&frame).clone();
    let active = vec![0; agents.len()];
    View::of(&Snapshot {
        scenario: &sc,
        tick: 7,
        t: 0.007,
        record: &record,
        agents: &agents,
        obstacles: &[],
        leader: None,
        flags: flags_of,
        misses,
        active: &active,
        round_trip_us: 123.0,
        rate_hz: 999.0,
        lost: 2,
        summary: v.current(),
    })
}

fn history() -> History {
    let h: VecDeque<f64> = (0..50).map(f64::from).collect();
    History { min_d: h.clone(), ln_h: h.clone(), margin: h }
}

/// Renders at width × height; the buffer and the clamped scroll.
fn render(v: &View, size: (u16, u16), scroll: usize) -> (ratatui::buffer::Buffer, usize) {
    let mut term = Terminal::new(TestBackend::new(size.0, size.1)).expect("test terminal");
    let mut out = 0;
    term.draw(|fr| out = draw(fr, v, &history(), scroll)).expect("draws");
    (term.backend().buffer().clone(), out)
}

fn lines(b: &ratatui::buffer::Buffer) -> Vec<String> {
    let w = b.area.width as usize;
    b.content.chunks(w).map(|row| row.iter().map(ratatui::buffer::Cell::symbol).collect()).collect()
}

/// The agent ids of the table's rows, top to bottom.
fn table_ids(l: &[String]) -> Vec<usize> {
    let header = l.iter().position(|x| x.contains("closest d")).expect("the agents table");
    l[header + 1..]
        .iter()
        .map_while(|row| row.trim_start_matches('│').split_whitespace().next().and_then(|s| s.parse().ok()))
        .collect()
}

#[test]
fn at_80x24_the_verdict_the_key_hints_and_every_agent_fit() {
    let misses = [0, 0, 5, 0, 0, 0, 0, 0];
    let fl = [0, 0, flags::MISSED, flags::MISSED | flags::REPLACED, 0, flags::FAULT | flags::DEAD, 0, 0];
    let (b, _) = render(&view(None, &fl, &misses, 0), (80, 24), 0);
    let l = lines(&b);
    let text = l.join("\n");
    assert!(l[0].contains("q: detach") && l[0].contains("↑↓: scroll"), "key hints: {}", l[0]);
    assert!(l[1].contains("DEGRADED │ swap │ tick 7"), "verdict first (agent 5 is dead): {}", l[1]);
    assert!(l[1].contains("999 ticks/s") && l[1].contains("rt 123 µs") && l[1].contains("lost 2"), "{}", l[1]);
    assert!(l[2].contains("min since tick 7:") && !l[2].contains("undefined"), "{}", l[2]);
    for h in ["c_i", "h⁰_i", "B_i", "closest d", "‖δ_i‖", "safety", "misses", "state"] {
        assert!(text.contains(h), "column {h} missing:\n{text}");
    }
    assert!(text.contains("d now") && text.contains("ln H now") && text.contains("margin now"), "{text}");
    let mut ids = table_ids(&l);
    assert_eq!(ids[0], 5, "the dead agent is listed first:\n{text}");
    ids.sort_unstable();
    assert_eq!(ids, (0..8).collect::<Vec<_>>(), "all 8 agents at 80×24:\n{text}");
    assert!(text.contains("agents, worst first: 1–8 of 8"), "{text}");
    let row =
        |id: usize| l.iter().find(|x| x.trim_start_matches('│').trim_start().starts_with(&format!("{id} "))).unwrap();
    assert!(row(2).contains("late") && row(2).contains(" 5 "), "{}", row(2));
    assert!(row(5).contains("DEAD") && row(0).contains("ok"));
    assert!(row(3).contains("guard"), "a control the world replaced says so before late: {}", row(3));
    assert!(text.contains("violations: 0 safety, 0 certificate"), "{text}");
}

#[test]
fn at_80_columns_a_long_header_cuts_the_scenario_name_not_the_figures() {
    let fl = [0, 0, 0, 0, 0, flags::FAULT, 0, 0];
    let mut v = view(None, &fl, &[0; 8], 0);
    (v.scenario, v.tick, v.t, v.rate_hz, v.round_trip_us, v.lost) =
        ("swap-r1.8-at-a-longer-radius".into(), 14_628, 14.628, 5127.0, 1650.0, 12_345);
    let (b, _) = render(&v, (80, 24), 0);
    let l = lines(&b);
    assert!(l[1].starts_with("│DEGRADED │ s"), "verdict and the name's start first: {}", l[1]);
    assert!(l[1].contains('…'), "the name is cut, and says so: {}", l[1]);
    for part in ["tick 14628", "14.628 s", "5127 ticks/s", "rt 1650 µs", "lost 12345"] {
        assert!(l[1].contains(part), "{part} missing from the header: {}", l[1]);
    }
    let (b, _) = render(&view(None, &fl, &[0; 8], 0), (80, 24), 0);
    assert!(lines(&b)[1].contains("DEGRADED │ swap │ tick 7"), "a short name is not cut: {}", lines(&b)[1]);
}

#[test]
fn a_collision_is_red_listed_and_its_agents_come_first() {
    let (b, _) = render(&view(Some(3), &[0; 8], &[0; 8], 0), (80, 24), 0);
    let l = lines(&b);
    let text = l.join("\n");
    assert!(l[1].contains("VIOLATED"), "{}", l[1]);
    assert_eq!(b[(2, 1)].fg, Color::Red, "the verdict is red");
    assert!(text.contains("collision"), "the violation is listed:\n{text}");
    let ids = table_ids(&l);
    assert_eq!(&ids[..2], &[3, 4], "the colliding pair first:\n{text}");
    let y = l.iter().position(|x| x.contains("closest d")).unwrap() + 1;
    let x = l[y].chars().position(|c| c == '3').expect("agent 3's id") as u16;
    assert_eq!(b[(x, y as u16)].fg, Color::Red, "agent 3's row is red");
    let x2 = l[y + 2].chars().position(|c| c.is_ascii_digit()).unwrap() as u16;
    assert_ne!(b[(x2, (y + 2) as u16)].fg, Color::Red, "a safe agent's row is not");
}

#[test]
fn a_short_terminal_scrolls_the_agent_table_and_says_so() {
    let v = view(Some(3), &[0; 8], &[0; 8], 0);
    let (b, _) = render(&v, (80, 20), 0);
    let l = lines(&b);
    let text = l.join("\n");
    let first = table_ids(&l);
    assert!(first.len() < 8 && first[..2] == [3, 4], "{first:?}:\n{text}");
    assert!(text.contains(&format!("1–{} of 8  ↑↓: scroll", first.len())), "{text}");
    let (b, scroll) = render(&v, (80, 20), 100);
    let rest = table_ids(&lines(&b));
    assert_eq!(scroll, 8 - first.len(), "the scroll stops at the last row");
    let mut all: Vec<usize> = first.iter().chain(&rest).copied().collect();
    all.sort_unstable();
    all.dedup();
    assert_eq!(all, (0..8).collect::<Vec<_>>(), "scrolling reaches every agent");
}

#[test]
fn ticks_outside_the_safe_set_are_counted_beside_the_minimum() {
    let (b, _) = render(&view(None, &[0; 8], &[0; 8], 4), (80, 24), 0);
    let l = lines(&b);
    assert!(l[2].contains("min since tick 3:") && l[2].contains("(undefined at 4)"), "{}", l[2]);
    assert!(l[1].contains("VIOLATED"), "{}", l[1]);
}

#[test]
fn the_final_view_says_the_run_ended_and_waits_for_a_key() {
    let mut v = view(None, &[0; 8], &[0; 8], 0);
    let done = v.summary.clone();
    v.end(End::RunEnded, &done);
    let (b, _) = render(&v, (80, 24), 0);
    let l = lines(&b);
    assert!(l[0].contains("run ended: press any key"), "{}", l[0]);
    assert!(!l[0].contains("q: detach"), "{}", l[0]);
    assert!(l[1].starts_with("│SAFE"), "{}", l[1]);
}

#[test]
fn waiting_for_a_world_says_for_which_run_and_how_to_stop() {
    let mut term = Terminal::new(TestBackend::new(80, 24)).expect("test terminal");
    term.draw(|fr| draw_waiting(fr, "swap", Duration::from_secs(60))).expect("draws");
    let text = lines(term.backend().buffer()).join("\n");
    assert!(text.contains("waiting for run \"swap\" (up to 60 s)"), "{text}");
    assert!(text.contains("world run SCENARIO --run-name swap") && text.contains("q or Ctrl-C: stop"), "{text}");
}

#[test]
fn keys_detach_and_scroll() {
    assert_eq!(key_of(KeyCode::Char('q'), KeyModifiers::NONE), Key::Quit);
    assert_eq!(key_of(KeyCode::Char('c'), KeyModifiers::CONTROL), Key::Quit);
    assert_eq!(key_of(KeyCode::Down, KeyModifiers::NONE), Key::Scroll(1));
    assert_eq!(key_of(KeyCode::PageUp, KeyModifiers::NONE), Key::Scroll(-10));
    assert_eq!(key_of(KeyCode::Char('x'), KeyModifiers::NONE), Key::Other);
}

#[test]
fn the_runs_last_tick_is_drawn_even_right_after_a_redraw() {
    let now = std::time::Instant::now();
    let just = now.checked_sub(Duration::from_millis(1)).unwrap_or(now);
    assert!(due(None, now, false), "the first sample is drawn");
    assert!(!due(Some(just), now, false), "redraws are throttled to one every {REDRAW:?}");
    assert!(due(Some(just), now, true), "the last tick is drawn, throttle or not");
    let long_ago = now.checked_sub(REDRAW).unwrap_or(now);
    assert!(due(Some(long_ago), now, false));
}

#[test]
fn the_near_assumption1_flag_is_in_the_agent_table_and_counted_in_the_header() {
    let quiet = view(None, &[0; 8], &[0; 8], 0);
    let l = lines(&render(&quiet, (80, 24), 0).0);
    assert!(l[3].contains("near Assumption 1: none flagged"), "header's bottom border: {}", l[3]);
    let mut v = quiet.clone();
    v.summary.beyond.near_assumption1.flag(3, 5);
    v.summary.beyond.near_assumption1.flag(6, 6);
    for a in &mut v.agents {
        a.near_now = a.id == 3;
        a.near_since = [3, 6].contains(&a.id).then_some(if a.id == 3 { 5 } else { 6 });
    }
    let (b, _) = render(&v, (80, 24), 0);
    let l = lines(&b);
    assert!(l[3].contains("near Assumption 1: 1 now, 2 flagged since tick 5"), "{}", l[3]);
    let row = |id: usize| {
        l.iter().find(|x| x.trim_start_matches('│').split_whitespace().next() == Some(&id.to_string())).cloned()
    };
    let (r3, r6, r0) = (row(3).expect("agent 3"), row(6).expect("agent 6"), row(0).expect("agent 0"));
    assert!(r3.trim_end_matches('│').trim_end().ends_with("NEAR"), "{r3}");
    assert!(r6.trim_end_matches('│').trim_end().ends_with("was"), "{r6}");
    assert!(r0.trim_end_matches('│').trim_end().ends_with('-'), "{r0}");
    assert!(l.iter().all(|x| x.chars().count() <= 80));
    let y = l.iter().position(|x| x == &r3).expect("row of agent 3");
    let x = r3.find("NEAR").map(|k| r3[..k].chars().count()).expect("NEAR");
    assert_eq!(b[(x as u16, y as u16)].fg, Color::Yellow, "a flagged agent's row is yellow");
}

/// The closest pair of agents and the closest agent to an obstacle are two
/// figures, each named, in the header and over the sparkline (the swap has
/// an obstacle: one number for both hid which one was close).
#[test]
fn agent_and_obstacle_distances_are_shown_apart() {
    let v = view(None, &[0; 8], &[0; 8], 0);
    let (agents, obstacles) = (v.now_d_agents.expect("8 agents"), v.now_d_obstacles.expect("the swap's obstacle"));
    assert!((agents - obstacles).abs() > 1e-3, "the two figures differ in the swap: {agents} {obstacles}");
    let text = lines(&render(&v, (80, 24), 0).0).join("\n");
    let sum = &v.summary;
    let header = format!("d {} obst {}", short(sum.min_agent_distance), short(sum.min_obstacle_distance));
    assert!(text.contains(&header), "{header} missing:\n{text}");
    let spark = format!("d now {} obst {}", short(Some(agents)), short(Some(obstacles)));
    assert!(text.contains(&spark), "{spark} missing:\n{text}");
}
