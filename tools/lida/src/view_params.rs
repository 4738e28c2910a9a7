//! The Foxglove Parameters panel of `lida view` (the SDK's `Parameters` capability): every
//! module instance's parameters as `INSTANCE.FIELD` (nested fields dotted), read from each
//! instance's `@params`; a value set in the panel is a live change, as `lida param set` makes
//! it (checked as at load, made at the cycle the run chooses, an event of the run), and the
//! answer holds the parameters that took effect. Bus calls run on a thread of their own, never
//! on the server's.

use foxglove::websocket::{
    AnyClient, GetParametersResponder, Parameter, ParameterHandler, ParameterValue,
    SetParametersResponder,
};
use serde_json::Value;
use std::collections::BTreeMap;
use std::time::Duration;

/// How long one instance is waited for.
const TIMEOUT: Duration = Duration::from_secs(5);

/// The parameters of run `run`'s `instances`, over `session`.
pub struct BusParameters {
    session: zenoh::Session,
    run: String,
    instances: Vec<String>,
}

impl BusParameters {
    /// The parameters of the module instances of `graph` in run `run`.
    pub fn new(session: &zenoh::Session, run: &str, graph: &lida_graph::Graph) -> Self {
        let instances = graph
            .instances
            .iter()
            .filter(|i| i.kind().is_some_and(|k| !k.owns_time()))
            .map(|i| i.name.clone())
            .collect();
        Self {
            session: session.clone(),
            run: run.to_owned(),
            instances,
        }
    }

    fn read(&self, names: &[String]) -> Vec<Parameter> {
        let mut out = Vec::new();
        for instance in &self.instances {
            let wanted = |name: &str| names.is_empty() || names.iter().any(|n| n == name);
            if !names.is_empty() && !names.iter().any(|n| n.starts_with(&format!("{instance}."))) {
                continue;
            }
            match crate::param::ask(&self.session, &self.run, instance, TIMEOUT) {
                Ok(params) => flatten(instance, &params, &mut |p| {
                    if wanted(&p.name) {
                        out.push(p);
                    }
                }),
                Err(e) => tracing::warn!("parameters of {instance}: {e:#}"),
            }
        }
        out
    }

    fn write(&self, parameters: Vec<Parameter>) -> Vec<Parameter> {
        let mut applied = Vec::new();
        for p in parameters {
            let (Some((instance, field)), Some(value)) = (p.name.split_once('.'), &p.value) else {
                continue;
            };
            let json = to_json(value);
            match crate::param::set(&self.session, &self.run, instance, field, json, TIMEOUT) {
                Ok(change) => {
                    tracing::info!(
                        "{} from trial {} step {}",
                        change.describe(),
                        change.trial,
                        change.step
                    );
                    applied.push(p);
                }
                Err(e) => tracing::warn!("{e:#}"),
            }
        }
        applied
    }
}

/// `value`'s scalars and arrays as parameters named `prefix.key` (objects go one level down).
fn flatten(prefix: &str, value: &Value, out: &mut dyn FnMut(Parameter)) {
    match value {
        Value::Object(fields) => {
            for (key, v) in fields {
                flatten(&format!("{prefix}.{key}"), v, out);
            }
        }
        other => {
            if let Some(value) = to_parameter(other) {
                out(Parameter {
                    name: prefix.to_owned(),
                    r#type: None,
                    value: Some(value),
                });
            }
        }
    }
}

fn to_parameter(value: &Value) -> Option<ParameterValue> {
    Some(match value {
        Value::Null => return None,
        Value::Bool(b) => ParameterValue::Bool(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) if !n.is_f64() => ParameterValue::Integer(i),
            _ => ParameterValue::Float64(n.as_f64()?),
        },
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Array(items) => {
            ParameterValue::Array(items.iter().filter_map(to_parameter).collect())
        }
        Value::Object(fields) => ParameterValue::Dict(
            fields
                .iter()
                .filter_map(|(k, v)| Some((k.clone(), to_parameter(v)?)))
                .collect::<BTreeMap<_, _>>(),
        ),
    })
}

fn to_json(value: &ParameterValue) -> Value {
    match value {
        ParameterValue::Integer(i) => Value::from(*i),
        ParameterValue::Float64(f) => Value::from(*f),
        ParameterValue::Bool(b) => Value::Bool(*b),
        ParameterValue::String(s) => Value::String(s.clone()),
        ParameterValue::Array(items) => Value::Array(items.iter().map(to_json).collect()),
        ParameterValue::Dict(fields) => Value::Object(
            fields
                .iter()
                .map(|(k, v)| (k.clone(), to_json(v)))
                .collect(),
        ),
    }
}

/// Shared between the server and the threads that answer it.
pub struct Handler(pub std::sync::Arc<BusParameters>);

impl ParameterHandler for Handler {
    fn get(
        &self,
        _client: AnyClient,
        names: Vec<String>,
        _request_id: Option<String>,
        responder: GetParametersResponder,
    ) {
        let bus = self.0.clone();
        std::thread::spawn(move || responder.respond(bus.read(&names)));
    }

    fn set(
        &self,
        _client: AnyClient,
        parameters: Vec<Parameter>,
        _request_id: Option<String>,
        responder: SetParametersResponder,
    ) {
        let bus = self.0.clone();
        std::thread::spawn(move || responder.respond(bus.write(parameters)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_round_trip_through_json_with_nested_fields_dotted() {
        let params = serde_json::json!({"base_activation": 1.0, "requires": ["a"], "n": 3,
            "learning_rate": {"policy": "dynamic", "params": {"theta": 0.5}}});
        let mut names = Vec::new();
        flatten("sms", &params, &mut |p| {
            assert_eq!(
                to_json(p.value.as_ref().unwrap()),
                params
                    .pointer(&format!("/{}", p.name[4..].replace('.', "/")))
                    .cloned()
                    .unwrap()
            );
            names.push(p.name);
        });
        names.sort();
        assert_eq!(
            names,
            [
                "sms.base_activation",
                "sms.learning_rate.params.theta",
                "sms.learning_rate.policy",
                "sms.n",
                "sms.requires"
            ]
        );
    }
}
