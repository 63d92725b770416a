//! The SPEC string that names an adversarial nominal controller and its
//! parameters, `KIND[:KEY=VALUE]...`, e.g. `chase:mag=20:seed=3` or
//! `random:mag=5:seed=7:hold=0.2` (docs/falsify.md §2). [`Adversary`]'s
//! `Display` is the canonical SPEC: it parses back to the same value.

use std::fmt;

/// Default magnitude of an adversary's command [m/s²] (5).
pub const DEFAULT_MAGNITUDE: f64 = 5.0;

/// Largest magnitude a SPEC may ask for [m/s²] (1000).
pub const MAX_MAGNITUDE: f64 = 1000.0;

/// Default hold of a `random` direction [s] (0.2).
pub const RANDOM_HOLD: f64 = 0.2;

/// Default hold of a `noise` draw [s] (0.05).
pub const NOISE_HOLD: f64 = 0.05;

/// Longest hold a SPEC may ask for [s] (10).
pub const MAX_HOLD: f64 = 10.0;

/// The kinds of adversarial nominal controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The scenario's own nominal, unchanged.
    Own,
    /// A random direction at `mag`, re-drawn every `hold` seconds.
    Random,
    /// Away from the goal at `mag`.
    Away,
    /// Towards the nearest sensed agent at `mag`.
    Chase,
    /// `mag` along the signs of the goal direction's components.
    BangBang,
    /// The scenario's own nominal plus a random push of `mag`, re-drawn
    /// every `hold` seconds.
    Noise,
    /// Straight at the goal at `mag`.
    Rush,
}

impl Kind {
    /// Every kind, in the order the tools list them.
    pub const ALL: [Kind; 7] =
        [Kind::Own, Kind::Random, Kind::Away, Kind::Chase, Kind::BangBang, Kind::Noise, Kind::Rush];

    /// The SPEC name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Kind::Own => "own",
            Kind::Random => "random",
            Kind::Away => "away",
            Kind::Chase => "chase",
            Kind::BangBang => "bangbang",
            Kind::Noise => "noise",
            Kind::Rush => "rush",
        }
    }

    /// The kind of a SPEC name.
    #[must_use]
    pub fn parse(name: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether the kind takes `mag` (every kind but `own`).
    #[must_use]
    pub fn has_magnitude(self) -> bool {
        self != Kind::Own
    }

    /// The default hold [s] of the kinds that draw at random (`random`,
    /// `noise`); `None` for the others.
    #[must_use]
    pub fn default_hold(self) -> Option<f64> {
        match self {
            Kind::Random => Some(RANDOM_HOLD),
            Kind::Noise => Some(NOISE_HOLD),
            _ => None,
        }
    }

    /// Whether a run of this kind is judged for liveness: the agents still
    /// pursue the scenario's own goals (`own`, `noise`).
    #[must_use]
    pub fn judges_liveness(self) -> bool {
        matches!(self, Kind::Own | Kind::Noise)
    }
}

/// One adversarial nominal controller: its kind and parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adversary {
    /// The kind.
    pub kind: Kind,
    /// ‖û_i‖ (or the push of `noise`) [m/s²]; unused by `own`
    /// (default [`DEFAULT_MAGNITUDE`]).
    pub mag: f64,
    /// The seed of every draw of the run: directions and delay jitter
    /// (default 0).
    pub seed: u64,
    /// How long a draw holds [s] (`random`, `noise`; defaults
    /// [`RANDOM_HOLD`], [`NOISE_HOLD`]; unused by the others).
    pub hold: f64,
}

impl Adversary {
    /// `kind` with its defaults and `seed`.
    #[must_use]
    pub fn new(kind: Kind, seed: u64) -> Self {
        Self { kind, mag: DEFAULT_MAGNITUDE, seed, hold: kind.default_hold().unwrap_or(RANDOM_HOLD) }
    }
}

impl fmt::Display for Adversary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.kind.name())?;
        if self.kind.has_magnitude() {
            write!(f, ":mag={}", self.mag)?;
        }
        write!(f, ":seed={}", self.seed)?;
        if self.kind.default_hold().is_some() {
            write!(f, ":hold={}", self.hold)?;
        }
        Ok(())
    }
}

/// A SPEC that does not parse: the SPEC and the rule it breaks.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--nominal `{spec}`: {rule}")]
pub struct SpecError {
    /// The SPEC as given.
    pub spec: String,
    /// The rule broken.
    pub rule: String,
}

/// Parses a SPEC, `KIND[:KEY=VALUE]...` with keys `mag` [m/s²], `seed`
/// and `hold` [s], each at most once.
///
/// # Errors
/// An unknown kind or key, a part that is not `KEY=VALUE`, a key given
/// twice or not taken by the kind, or a value out of its range.
pub fn parse(spec: &str) -> Result<Adversary, SpecError> {
    let fail = |rule: String| SpecError { spec: spec.to_owned(), rule };
    let mut parts = spec.split(':');
    let name = parts.next().unwrap_or_default();
    let kind = Kind::parse(name).ok_or_else(|| {
        let names: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
        fail(format!("`{name}` is not an adversary kind (expected one of {})", names.join(", ")))
    })?;
    let mut adversary = Adversary::new(kind, 0);
    let mut seen: Vec<&str> = Vec::new();
    for part in parts {
        let (key, value) = part.split_once('=').ok_or_else(|| fail(format!("`{part}` is not KEY=VALUE")))?;
        if seen.contains(&key) {
            return Err(fail(format!("`{key}` is given twice")));
        }
        seen.push(key);
        set(&mut adversary, key, value).map_err(fail)?;
    }
    Ok(adversary)
}

/// Sets one parameter of `a` from its text; the rule broken otherwise.
fn set(a: &mut Adversary, key: &str, value: &str) -> Result<(), String> {
    match key {
        "mag" if !a.kind.has_magnitude() => Err(format!("`{}` takes no mag", a.kind.name())),
        "mag" => {
            a.mag = ranged(value, MAX_MAGNITUDE)
                .ok_or_else(|| format!("mag must be a number in (0, {MAX_MAGNITUDE}] m/s² (got `{value}`)"))?;
            Ok(())
        }
        "seed" => {
            a.seed = value.parse().map_err(|_| format!("seed must be an integer in [0, 2^64) (got `{value}`)"))?;
            Ok(())
        }
        "hold" if a.kind.default_hold().is_none() => {
            Err(format!("`{}` takes no hold (only random and noise do)", a.kind.name()))
        }
        "hold" => {
            a.hold = ranged(value, MAX_HOLD)
                .ok_or_else(|| format!("hold must be a number in (0, {MAX_HOLD}] s (got `{value}`)"))?;
            Ok(())
        }
        _ => Err(format!("`{key}` is not a parameter (expected mag, seed or hold)")),
    }
}

/// `value` as a number in (0, `max`] (positive containment: NaN fails).
fn ranged(value: &str, max: f64) -> Option<f64> {
    value.parse::<f64>().ok().filter(|v| *v > 0.0 && *v <= max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_canonical_spec_parses_back() {
        for kind in Kind::ALL {
            let a = Adversary { kind, mag: 12.5, seed: 42, hold: kind.default_hold().unwrap_or(RANDOM_HOLD) };
            let text = a.to_string();
            let b = parse(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(b.to_string(), text);
            assert_eq!((b.kind, b.seed), (kind, 42));
        }
        let c = parse("chase:mag=20").map(|a| a.to_string());
        assert_eq!(c, Ok("chase:mag=20:seed=0".to_owned()));
        assert_eq!(parse("random:mag=5:seed=7").map(|a| a.to_string()), Ok("random:mag=5:seed=7:hold=0.2".into()));
    }

    #[test]
    fn a_bad_spec_names_the_rule() {
        let table = [
            ("sprint", "is not an adversary kind"),
            ("chase:20", "is not KEY=VALUE"),
            ("chase:mag=0", "mag must be a number in (0, 1000]"),
            ("chase:mag=NaN", "mag must be"),
            ("chase:mag=1e9", "mag must be"),
            ("own:mag=3", "takes no mag"),
            ("away:hold=1", "takes no hold"),
            ("random:seed=-1", "seed must be an integer"),
            ("random:mag=1:mag=2", "given twice"),
            ("random:speed=1", "is not a parameter"),
            ("", "is not an adversary kind"),
        ];
        for (spec, rule) in table {
            let e = parse(spec).map(|a| a.to_string()).unwrap_err();
            assert_eq!(e.spec, spec);
            assert!(e.rule.contains(rule), "{spec}: {}", e.rule);
            assert!(e.to_string().starts_with("--nominal `"), "{e}");
        }
    }
}
