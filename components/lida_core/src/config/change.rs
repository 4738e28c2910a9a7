//! Non-stationary worlds as a world file declares them: `[[event]]` (a change from a point of
//! the run on) and `[[regime]]` (a Markov switch between the world's values and a regime's),
//! each with a `set` table of paths (`box.<name|*>.mass`, `robot.turn_gain`, ...) to values.
//!
//! Trials and steps count from 0, as in stamps, traces and JSON reports. What the paths mean,
//! and how a `set` table becomes changes of a [`WorldConfig`], is `setting.rs`'s.

use serde::de::{self, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;

use super::setting::{Setting, parse_set};
use super::world::WorldConfig;
use crate::InvalidConfig;

/// Name of the world's own values, when no regime is switched on (in traces and reports).
pub const BASE_REGIME: &str = "base";

/// A `set` table: world paths to their new values.
pub type SetTable = BTreeMap<String, SetValue>;

/// A change that applies from a point of the run on (`[[event]]`), in later trials too.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventConfig {
    /// When it applies.
    pub at: EventTime,
    /// What it sets: world paths to values.
    pub set: SetTable,
}

/// When an event applies: at the start of trial `trial`, or with `step` at the start of that
/// cycle of the trial, before the step's physics. Both count from 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventTime {
    /// The trial (from 0).
    pub trial: u32,
    /// The step within the trial (from 0); missing: the trial's start (step 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<u32>,
}

impl EventConfig {
    /// The event in words, as a trace line or a report names it: `trial 2 step 0:
    /// box.*.mass = 4, robot.turn_gain = -1` (trials and steps from 0, as in the file).
    pub fn describe(&self) -> String {
        let (trial, step) = self.at.key();
        let sets: Vec<String> = self
            .set
            .iter()
            .map(|(path, value)| match value {
                SetValue::Bool(b) => format!("{path} = {b}"),
                SetValue::Number(n) => format!("{path} = {n}"),
                other => format!("{path} = {}", other.kind()),
            })
            .collect();
        format!("trial {trial} step {step}: {}", sets.join(", "))
    }
}

impl EventTime {
    /// (trial, step), the order events apply in.
    pub fn key(self) -> (u32, u32) {
        (self.trial, self.step.unwrap_or(0))
    }
}

/// A Markov switch (`[[regime]]`): every `block_steps` steps of a trial, with probability
/// `1 − stay_probability`, the world switches between its own values and the regime's `set`.
/// Each trial starts in the world's own values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegimeConfig {
    /// Name, shown in traces and reports while the regime is switched on.
    pub name: String,
    /// Steps per block: the switch is drawn at every step that is a positive multiple of it.
    pub block_steps: u32,
    /// Probability of staying in the current state at a block's end, in [0, 1].
    pub stay_probability: f64,
    /// The values in force while switched on: world paths to values.
    pub set: SetTable,
}

/// A value in a `set` table, as written: checked against its path's type by validation.
#[derive(Clone, Debug, PartialEq)]
pub enum SetValue {
    /// `true` or `false`.
    Bool(bool),
    /// An integer or a float.
    Number(f64),
    /// A string (never right: no path takes one; kept to say so).
    Text(String),
    /// An array (never right).
    Array,
    /// A table (never right: a path is one quoted key, `"robot.turn_gain" = -1`).
    Table,
}

impl SetValue {
    /// What kind of value it is, for errors ("a number", "a string", ...).
    pub fn kind(&self) -> String {
        match self {
            SetValue::Bool(b) => format!("`{b}`"),
            SetValue::Number(n) => format!("the number {n}"),
            SetValue::Text(s) => format!("the string {s:?}"),
            SetValue::Array => "an array".into(),
            SetValue::Table => {
                "a table (a path is one quoted key: `\"robot.turn_gain\" = -1`)".into()
            }
        }
    }
}

impl Serialize for SetValue {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            SetValue::Bool(b) => serializer.serialize_bool(*b),
            SetValue::Number(n) => serializer.serialize_f64(*n),
            SetValue::Text(s) => serializer.serialize_str(s),
            SetValue::Array => serializer.collect_seq(std::iter::empty::<bool>()),
            SetValue::Table => serializer.collect_map(std::iter::empty::<(bool, bool)>()),
        }
    }
}

impl<'de> Deserialize<'de> for SetValue {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(SetValueVisitor)
    }
}

/// Takes any value, so that a wrong type is validation's error (with the path and a
/// suggestion), not the parser's.
struct SetValueVisitor;

impl<'de> Visitor<'de> for SetValueVisitor {
    type Value = SetValue;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a value")
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<SetValue, E> {
        Ok(SetValue::Bool(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<SetValue, E> {
        Ok(SetValue::Number(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<SetValue, E> {
        Ok(SetValue::Number(v as f64))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<SetValue, E> {
        Ok(SetValue::Number(v))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<SetValue, E> {
        Ok(SetValue::Text(v.to_owned()))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SetValue, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(SetValue::Array)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<SetValue, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(SetValue::Table)
    }
}

/// A world's events and regimes, checked and resolved against it: what the environment
/// applies, and what validation checks (by compiling it once).
#[derive(Clone, Debug, Default)]
pub struct Changes {
    /// The events in the order they apply: by (trial, step), then as written.
    pub events: Vec<Event>,
    /// The regimes as written.
    pub regimes: Vec<Regime>,
}

/// An event, resolved.
#[derive(Clone, Debug)]
pub struct Event {
    /// (trial, step) from which it holds.
    pub at: (u32, u32),
    /// What it sets, `*` entries first.
    pub settings: Vec<Setting>,
    /// It in words ([`EventConfig::describe`]).
    pub words: String,
}

/// A regime, resolved.
#[derive(Clone, Debug)]
pub struct Regime {
    /// Its name.
    pub name: String,
    /// Steps per block (at least 1).
    pub block_steps: u32,
    /// Probability of staying at a block's end, in [0, 1].
    pub stay_probability: f64,
    /// What it sets while switched on, `*` entries first.
    pub settings: Vec<Setting>,
}

impl Changes {
    /// Checks and resolves `world`'s events and regimes; errors name the config path.
    pub fn compile(world: &WorldConfig) -> Result<Changes, InvalidConfig> {
        let mut events = world
            .events
            .iter()
            .enumerate()
            .map(|(i, e)| {
                Ok(Event {
                    at: e.at.key(),
                    settings: parse_set(world, &format!("event[{i}].set"), &e.set)?,
                    words: e.describe(),
                })
            })
            .collect::<Result<Vec<_>, InvalidConfig>>()?;
        // Stable: events at the same time apply as written.
        events.sort_by_key(|e| e.at);
        let mut regimes = Vec::with_capacity(world.regimes.len());
        for (i, r) in world.regimes.iter().enumerate() {
            check_regime(i, r, &world.regimes[..i])?;
            regimes.push(Regime {
                name: r.name.clone(),
                block_steps: r.block_steps,
                stay_probability: r.stay_probability,
                settings: parse_set(world, &format!("regime[{i}].set"), &r.set)?,
            });
        }
        Ok(Changes { events, regimes })
    }

    /// Whether the world never changes.
    pub fn is_empty(&self) -> bool {
        self.events.is_empty() && self.regimes.is_empty()
    }

    /// Whether an event takes effect exactly at `step` of `trial`.
    pub fn event_at(&self, trial: u32, step: u32) -> bool {
        self.events.iter().any(|e| e.at == (trial, step))
    }

    /// The world in force at `step` of `trial`: `base`, then every event from before or at
    /// that point in order, then the set of each regime switched on (`switched[i]` for
    /// regime `i`), in order.
    pub fn effective(
        &self,
        base: &WorldConfig,
        trial: u32,
        step: u32,
        switched: &[bool],
    ) -> WorldConfig {
        let mut world = base.clone();
        for event in self.events.iter().take_while(|e| e.at <= (trial, step)) {
            event.settings.iter().for_each(|s| s.apply(&mut world));
        }
        for (regime, _) in self.regimes.iter().zip(switched).filter(|(_, on)| **on) {
            regime.settings.iter().for_each(|s| s.apply(&mut world));
        }
        world
    }

    /// The name of the regime in force: [`BASE_REGIME`] when none is switched on, else the
    /// names of those switched on, joined by `+`.
    pub fn label(&self, switched: &[bool]) -> String {
        let on: Vec<&str> = self
            .regimes
            .iter()
            .zip(switched)
            .filter(|(_, on)| **on)
            .map(|(r, _)| r.name.as_str())
            .collect();
        if on.is_empty() {
            BASE_REGIME.to_owned()
        } else {
            on.join("+")
        }
    }
}

/// A regime's name (unique, not `base`, no `.`, `+` or space), block and probability.
fn check_regime(i: usize, r: &RegimeConfig, before: &[RegimeConfig]) -> Result<(), InvalidConfig> {
    let at = |field: &str| format!("regime[{i}].{field}");
    if r.name.is_empty() || r.name == BASE_REGIME || r.name.contains(['.', '+', ' ']) {
        return Err(InvalidConfig::new(
            at("name"),
            format!(
                "`{}`: a regime's name is non-empty, not `{BASE_REGIME}`, without `.`, `+` or spaces",
                r.name
            ),
        ));
    }
    if before.iter().any(|b| b.name == r.name) {
        return Err(InvalidConfig::new(
            at("name"),
            format!("`{}` is used twice", r.name),
        ));
    }
    if r.block_steps == 0 {
        return Err(InvalidConfig::new(at("block_steps"), "must be at least 1"));
    }
    if !(0.0..=1.0).contains(&r.stay_probability) {
        return Err(InvalidConfig::new(
            at("stay_probability"),
            format!("must lie in [0, 1], got {}", r.stay_probability),
        ));
    }
    Ok(())
}
