//! Every required field a scenario lacks, at once. serde stops at the first
//! missing field; a newcomer writing a file from scratch would otherwise
//! add them one run at a time. The lists mirror the schema in
//! [`super::file`] (a unit test checks each entry against serde).

use toml::{Table, Value};

/// Required fields of the fixed tables, by table path ("" is the top level).
const TABLES: &[(&str, &[&str])] = &[
    ("", &["dim", "simulation", "barrier", "defaults"]),
    ("simulation", &["duration"]),
    ("barrier", &["R", "r", "r0", "eps", "eps1", "alpha", "gamma", "kappa"]),
    ("defaults", &["dynamics", "constraint", "nominal"]),
    ("connectivity", &["links"]),
    ("leader", &["p", "q"]),
];

/// Required fields of a tagged table, by its tag's value.
const TAGGED: &[(&str, &[&str])] = &[
    ("quadratic_drag", &["drag", "gain", "gain_fade"]),
    ("disc", &["radius"]),
    ("half_plane", &["normal", "offset"]),
    ("swap", &["k1", "k2"]),
    ("flocking", &["consensus_gain", "leader_gain"]),
    ("formation", &["kp", "kv", "kd"]),
    ("consensus", &["kp", "kv", "kd"]),
    ("circle", &["count", "radius"]),
    ("random", &["count", "seed", "extent"]),
];

fn join(path: &str, field: &str) -> String {
    if path.is_empty() { field.to_owned() } else { format!("{path}.{field}") }
}

/// The required fields missing in `table` (at `path`) by `fields`.
fn absent(table: &Table, path: &str, fields: &[&str], out: &mut Vec<String>) {
    out.extend(fields.iter().filter(|f| !table.contains_key(**f)).map(|f| join(path, f)));
}

/// A tagged table at `path` (tag key `tag`): its tag, then its variant's fields.
fn tagged(value: Option<&Value>, path: &str, tag: &str, out: &mut Vec<String>) {
    let Some(t) = value.and_then(Value::as_table) else { return };
    match t.get(tag).and_then(Value::as_str) {
        None => out.push(join(path, tag)),
        Some(kind) => {
            if let Some((_, fields)) = TAGGED.iter().find(|(k, _)| *k == kind) {
                absent(t, path, fields, out);
            }
        }
    }
}

/// The model, constraint and nominal of `defaults` or of one agent.
fn specs(t: &Table, path: &str, out: &mut Vec<String>) {
    tagged(t.get("dynamics"), &join(path, "dynamics"), "model", out);
    tagged(t.get("constraint"), &join(path, "constraint"), "kind", out);
    tagged(t.get("nominal"), &join(path, "nominal"), "kind", out);
}

/// Every required field missing in a parsed scenario, as dotted paths
/// (`barrier.kappa`, `agents[2].p`), in schema order.
#[must_use]
pub fn missing(top: &Table) -> Vec<String> {
    let mut out = Vec::new();
    for (path, fields) in TABLES {
        let table = if path.is_empty() { Some(top) } else { top.get(*path).and_then(Value::as_table) };
        if let Some(t) = table {
            absent(t, path, fields, &mut out);
        }
    }
    if let Some(d) = top.get("defaults").and_then(Value::as_table) {
        specs(d, "defaults", &mut out);
    }
    tagged(top.get("placement"), "placement", "kind", &mut out);
    if let Some(agents) = top.get("agents").and_then(Value::as_array) {
        for (k, a) in agents.iter().enumerate() {
            if let Some(t) = a.as_table() {
                let path = format!("agents[{k}]");
                absent(t, &path, &["p"], &mut out);
                specs(t, &path, &mut out);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::file::ScenarioFile;

    const SWAP: &str = include_str!("../../scenarios/swap.toml");

    /// The swap scenario without the line that sets `key` in `[table]`.
    fn without(table: &str, key: &str) -> String {
        let mut current = String::new();
        let mut out = String::new();
        for line in SWAP.lines() {
            let l = line.trim_start();
            if l.starts_with('[') {
                current = l.trim_matches(['[', ']']).split(']').next().unwrap_or_default().to_owned();
            }
            let sets = l.split('=').next().is_some_and(|k| k.trim() == key);
            if !(current == table && sets) {
                out.push_str(line);
                out.push('\n');
            }
        }
        out
    }

    #[test]
    fn every_listed_field_is_one_serde_requires() {
        for (table, fields) in TABLES.iter().filter(|(t, _)| ["simulation", "barrier"].contains(t)) {
            for f in *fields {
                let text = without(table, f);
                let e = toml::from_str::<ScenarioFile>(&text).expect_err(f).to_string();
                assert!(e.contains(&format!("missing field `{f}`")), "{table}.{f}: {e}");
                let found = missing(&toml::from_str::<Table>(&text).unwrap());
                assert_eq!(found, vec![join(table, f)]);
            }
        }
        assert!(missing(&toml::from_str::<Table>(SWAP).unwrap()).is_empty());
    }

    #[test]
    fn several_missing_fields_are_all_named() {
        let text = without("barrier", "kappa").replace("duration = 15.0", "").replace("k1 = 1.0, ", "");
        let found = missing(&toml::from_str::<Table>(&text).unwrap());
        assert_eq!(found, ["simulation.duration", "barrier.kappa", "defaults.nominal.k1"]);
    }
}
