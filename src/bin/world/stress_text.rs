//! `world stress`'s report for people, all its text in one place: the
//! table (one row per setting), then each setting's stages, the bridge's
//! stage (agents on other hosts), the misses, the real-time grants and the
//! verdict.

use safeswarm_world::runtime::RtReport;
use safeswarm_world::stress::{StressReport, StressRow};

/// The report (the text printed): the table, then every setting.
#[must_use]
pub fn report(r: &StressReport) -> String {
    let mut s = String::new();
    let first = &r.rows[0];
    w!(s, "{}: stress at {} Hz, {} agents, wake {}", r.scenario_name, first.rate_hz, first.agents, first.wake);
    w!(s, "{TABLE_HEADER}");
    for row in &r.rows {
        w!(s, "{}", table_row(row));
    }
    for row in &r.rows {
        s.push_str(&setting(row));
    }
    match r.first_unsafe_delay_us {
        Some(d) => w!(s, "\nsafety or the certificate first broke at an injected delay of {d} µs"),
        None => w!(s, "\nsafety and the certificate held at every setting"),
    }
    s.truncate(s.trim_end().len());
    s
}

/// The header of [`table_row`].
const TABLE_HEADER: &str = "delay_us  jitter_us      ticks   misses  miss_%   rt_p50   rt_p99  rt_p999   rt_max  \
                                floor_p50 floor_p99  x_p50  x_p99  safety  certificate";

/// One line per setting [µs], for the sweep's table.
fn table_row(r: &StressRow) -> String {
    let rt = &r.stages.round_trip;
    let (fp50, fp99) =
        r.floor.as_ref().map_or((f64::NAN, f64::NAN), |f| (f.stages.round_trip.p50, f.stages.round_trip.p99));
    let (x50, x99) = r.ratio_to_floor.map_or((f64::NAN, f64::NAN), |x| (x.p50, x.p99));
    let held = |b| if b { "held" } else { "BROKEN" };
    format!(
        "{:>8.0} {:>10.0} {:>10} {:>8} {:>7.3} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>10.1} {:>9.1} {:>6.2} {:>6.2}  {:<6}  {}",
        r.delay_us,
        r.jitter_us,
        r.summary.ticks,
        r.misses.total,
        100.0 * r.misses.fraction,
        rt.p50,
        rt.p99,
        rt.p999,
        rt.max,
        fp50,
        fp99,
        x50,
        x99,
        held(r.safety_held),
        held(r.certificate_held)
    )
}

/// One setting after the table: its stages [µs], the bridge's, the
/// misses, the real-time grants and the verdict.
fn setting(row: &StressRow) -> String {
    let mut s = String::new();
    w!(s, "\ndelay {} µs (jitter {} µs, {}), stages [µs]:", row.delay_us, row.jitter_us, row.jitter);
    let st = &row.stages;
    let lines = [
        ("round trip", &st.round_trip),
        ("sense delivery", &st.sense_delivery),
        ("agent compute", &st.agent_compute),
        ("command delivery", &st.command_delivery),
        ("integration", &st.integration),
        ("tick lateness", &st.tick_lateness),
        ("tick-to-tick jitter", &st.tick_jitter),
    ];
    for (what, p) in lines {
        w!(s, "  {what:>20}: {p}");
    }
    if let Some(f) = &row.floor {
        let p = &f.stages.round_trip;
        w!(s, "  {:>20}: {p} ({} ticks, {} over the period)", "raw iceoryx2 floor", f.ticks, f.misses);
    }
    row.bridge.iter().flat_map(bridge_lines).for_each(|l| w!(s, "{l}"));
    w!(s, "  periods skipped by a late loop (re-phased): {}", st.skipped_periods);
    if row.wake == "futex" {
        let rest = if (st.segment_agents as usize) < row.agents { " (the others on their events)" } else { "" };
        w!(s, "  agents on the wake segment: {} of {}{rest}", st.segment_agents, row.agents);
    }
    if st.wake_nudged > 0 {
        w!(s, "  agents the world woke itself (their wave's waker stopped): {}", st.wake_nudged);
    }
    let worst = row.misses.per_second.iter().max().copied().unwrap_or(0);
    w!(
        s,
        "  seconds without a miss: {} of {} complete; worst second: {worst} misses",
        row.misses.clean_seconds,
        row.misses.complete_seconds
    );
    w!(
        s,
        "  misses: {} of {} agent-ticks ({:.3} %); per agent {:?}",
        row.misses.total,
        row.misses.agent_ticks,
        100.0 * row.misses.fraction,
        row.misses.per_agent
    );
    row.cpu.iter().for_each(|c| w!(s, "{}", cpu_line(c)));
    row.rt.iter().flat_map(rt_lines).for_each(|l| w!(s, "{l}"));
    w!(s, "  verdict: {}", row.summary.verdict);
    s
}

/// CPU per tick, for people: each of the world's threads, an agent (mean
/// and largest), and every process together against the CPUs there are.
fn cpu_line(c: &safeswarm_world::runtime::CpuFigures) -> String {
    let threads: Vec<String> = c.world.iter().map(|t| format!("{} {:.1}", t.name, t.us_per_tick)).collect();
    format!(
        "  CPU per tick [µs] over {:.1} s: {}; an agent {:.2} (largest {:.2}, {} read); all processes {:.2} of {} CPUs",
        c.window_s,
        threads.join(", "),
        c.agent_mean_us,
        c.agent_max_us,
        c.agents_measured,
        c.cpus,
        c.available_cpus
    )
}

/// A stress setting's real-time grants, for people: the world's, each
/// agent's, what idle CPUs did, and what was refused.
fn rt_lines(rt: &RtReport) -> Vec<String> {
    let g = |who: &str, g: &safeswarm_os::rt::Grant| {
        format!(
            "{who} {} priority {} on CPUs {:?}, {} KiB locked, {} KiB of code on 2 MiB pages",
            g.policy, g.priority, g.cpus, g.locked_kib, g.huge_code_kib
        )
    };
    let mut lines = vec![format!("  real time ({}): {}", rt.placement, g("world", &rt.world))];
    lines.extend(rt.agents.iter().enumerate().map(|(i, a)| format!("             {}", g(&format!("agent {i}"), a))));
    lines.extend(rt.bridge.iter().map(|b| format!("             {}", g("bridge", b))));
    let idle = &rt.idle;
    lines.push(match (&idle.refused, idle.held_us) {
        (Some(refused), _) => format!("  refused: {refused}"),
        (None, Some(us)) => format!(
            "  idle CPUs: {} (wake-up latency held at {us} µs, cpuidle driver {})",
            idle.asked,
            idle.driver.as_deref().unwrap_or("none")
        ),
        (None, None) => format!("  idle CPUs: {} (the machine's idle states)", idle.asked),
    });
    lines.extend(rt.world.refused.iter().map(|r| format!("  refused: {r}")));
    lines
}

/// The bridge's stage of a stress row, for people: this host's agents'
/// round trip beside all agents', what the bridge adds per remote
/// agent-tick, the Zenoh round trip alone and the raw Zenoh floor [µs].
fn bridge_lines(bridge: &serde_json::Value) -> Vec<String> {
    let f = |v: &serde_json::Value| {
        let q = |k: &str| v[k].as_f64().map_or_else(|| "-".to_owned(), |x| format!("{x:.1}"));
        format!("p50 {} p99 {} max {} µs", q("p50"), q("p99"), q("max"))
    };
    let stage = &bridge["stage"];
    let mut v = vec![
        format!("  {:>20}: {}", "host A's agents", f(&bridge["local_round_trip"])),
        format!("  {:>20}: {} ({} commands)", "bridge stage", f(&stage["added_round_trip"]), stage["commands"]),
        format!("  {:>20}: {}", "Zenoh link alone", f(&stage["link_round_trip"])),
    ];
    if stage["floor"].is_object() {
        v.push(format!(
            "  {:>20}: {} ({} pings)",
            "raw Zenoh floor",
            f(&stage["floor"]["round_trip"]),
            stage["floor"]["pings"]
        ));
    }
    v
}
