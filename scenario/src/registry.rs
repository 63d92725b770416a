//! User-registered kinds: a program that builds a [`Registry`] and
//! installs it before loading a scenario can name its own models
//! (`dynamics = { model = "KIND", … }`) and nominal controllers
//! (`nominal = { kind = "KIND", … }`) in the TOML, with no change to
//! safeswarm's code. The constructor gets the table's other fields and
//! returns the model (or controller), or the rule they break.
//!
//! A run's processes must agree: the world's children are its own
//! executable (docs/extending.md), so a user binary that installs its
//! registry and then calls the world's main is its own agents and monitors
//! too. A kind nobody registered is bad input naming the file, the field
//! and every known kind.
//!
//! Each distinct (kind, fields) is built once and kept for the process's
//! life (the specs that hold it are `Copy`), so loading a scenario again
//! builds nothing new.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Mutex, RwLock};

use safeswarm_control::dynamics::{CustomModel, Dynamics};
use safeswarm_control::nominal::{CustomNominal, NominalController};

/// Builds a model from its table's fields (without `model`).
pub type ModelMaker = fn(&toml::Table) -> Result<Box<dyn Dynamics + Send + Sync>, String>;
/// Builds a nominal controller from its table's fields (without `kind`).
pub type NominalMaker = fn(&toml::Table) -> Result<Box<dyn NominalController + Send + Sync>, String>;

/// The built-in model names.
pub const BUILTIN_MODELS: [&str; 2] = ["double_integrator", "quadratic_drag"];
/// The built-in nominal controller names.
pub const BUILTIN_NOMINALS: [&str; 4] = ["swap", "flocking", "formation", "consensus"];

/// The user's kinds.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    models: BTreeMap<String, ModelMaker>,
    nominals: BTreeMap<String, NominalMaker>,
}

static INSTALLED: RwLock<Option<Registry>> = RwLock::new(None);
/// Built models by key.
static MODELS: Mutex<Option<HashMap<String, CustomModel>>> = Mutex::new(None);
/// Built nominal controllers by key.
static NOMINALS: Mutex<Option<HashMap<String, CustomNominal>>> = Mutex::new(None);

impl Registry {
    /// No kinds.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds model `kind` (a built-in name is kept: built-ins win).
    #[must_use]
    pub fn model(mut self, kind: &str, make: ModelMaker) -> Self {
        self.models.insert(kind.to_owned(), make);
        self
    }

    /// Adds nominal controller `kind` (a built-in name is kept: built-ins win).
    #[must_use]
    pub fn nominal(mut self, kind: &str, make: NominalMaker) -> Self {
        self.nominals.insert(kind.to_owned(), make);
        self
    }

    /// Makes this the process's registry (every later scenario load uses it).
    pub fn install(self) {
        *INSTALLED.write().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(self);
    }
}

fn installed<T>(f: impl FnOnce(&Registry) -> T) -> T {
    let guard = INSTALLED.read().unwrap_or_else(std::sync::PoisonError::into_inner);
    f(guard.as_ref().unwrap_or(&Registry::default()))
}

/// The canonical key of a configuration: the kind and its fields (TOML
/// tables are sorted by key).
fn key(kind: &str, fields: &toml::Table) -> String {
    format!("{kind} {}", toml::Value::Table(fields.clone()))
}

/// Ok if model `kind` is registered; else the message naming it and
/// every known kind (`builtin` and the registered ones).
///
/// # Errors
/// `kind` is not registered.
pub fn check_model(kind: &str, builtin: &[&str]) -> Result<(), String> {
    installed(|r| check(kind, builtin, r.models.keys()))
}

/// Ok if nominal controller `kind` is registered; else the message naming
/// it and every known kind.
///
/// # Errors
/// `kind` is not registered.
pub fn check_nominal(kind: &str, builtin: &[&str]) -> Result<(), String> {
    installed(|r| check(kind, builtin, r.nominals.keys()))
}

fn check<'a>(kind: &str, builtin: &[&str], registered: impl Iterator<Item = &'a String> + Clone) -> Result<(), String> {
    if registered.clone().any(|k| k == kind) {
        return Ok(());
    }
    let names: Vec<String> =
        builtin.iter().map(|k| format!("`{k}`")).chain(registered.map(|k| format!("`{k}`"))).collect();
    Err(format!("unknown variant `{kind}`, expected one of {}", names.join(", ")))
}

/// Every model a scenario may name, for an error message.
#[must_use]
pub fn known_models() -> String {
    installed(|r| {
        BUILTIN_MODELS.iter().copied().chain(r.models.keys().map(String::as_str)).collect::<Vec<_>>().join(", ")
    })
}

/// Every nominal controller a scenario may name, for an error message.
#[must_use]
pub fn known_nominals() -> String {
    installed(|r| {
        BUILTIN_NOMINALS.iter().copied().chain(r.nominals.keys().map(String::as_str)).collect::<Vec<_>>().join(", ")
    })
}

/// Registered model `kind` built from `fields`.
///
/// # Errors
/// `kind` is not registered (`None`), or its constructor refused the fields.
pub fn model(kind: &str, fields: &toml::Table) -> Option<Result<CustomModel, String>> {
    let make = installed(|r| r.models.get(kind).copied())?;
    let key = key(kind, fields);
    let mut cache = MODELS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let cache = cache.get_or_insert_with(HashMap::new);
    if let Some(m) = cache.get(&key) {
        return Some(Ok(*m));
    }
    Some(make(fields).map(|d| {
        let m = CustomModel { key: Box::leak(key.clone().into_boxed_str()), dynamics: Box::leak(d) };
        cache.insert(key, m);
        m
    }))
}

/// Registered nominal controller `kind` built from `fields`.
///
/// # Errors
/// `kind` is not registered (`None`), or its constructor refused the fields.
pub fn nominal(kind: &str, fields: &toml::Table) -> Option<Result<CustomNominal, String>> {
    let make = installed(|r| r.nominals.get(kind).copied())?;
    let key = key(kind, fields);
    let mut cache = NOMINALS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let cache = cache.get_or_insert_with(HashMap::new);
    if let Some(n) = cache.get(&key) {
        return Some(Ok(*n));
    }
    Some(make(fields).map(|c| {
        let n = CustomNominal { key: Box::leak(key.clone().into_boxed_str()), controller: Box::leak(c) };
        cache.insert(key, n);
        n
    }))
}
