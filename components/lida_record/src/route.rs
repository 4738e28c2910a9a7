//! Where a key of a run goes: each key `lida/<run>/<component>/<port>` is decoded once, against
//! the run's graph, into a [`Route`], and the recorder matches on that. The graph, not the
//! default instance names, says which component is the environment and what type each port
//! carries, so renamed instances and external components route like the built-in ones.

use crate::schemas;
use lida_graph::graph::{CONTROL, REWIND};
use lida_graph::{Direction, Graph, MessageType, PortRef, Role, ports};
use std::sync::Arc;

/// The root chunk of every key (as `lida_transport::keys::ROOT`, which this crate does not
/// depend on).
const ROOT: &str = "lida";

/// An output of the graph: the index of its instance in [`Graph::instances`] and of the
/// output in that instance's outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PortId {
    /// The instance.
    pub instance: usize,
    /// Its output.
    pub output: usize,
}

/// What a key of the run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Route {
    /// `control/<what>`: the runtime's start and stop signals; not recorded.
    Control,
    /// `control/rewind`: a restarted run goes on from the start of a trial; recorded, and
    /// what the recording holds of that trial and later is dropped.
    Rewind,
    /// The environment's substep frames (raw frames over Zenoh, or JSON).
    Substeps,
    /// The environment's sensory frame: recorded, and drawn for Foxglove.
    Frame,
    /// The environment's report: the run's last message.
    Report,
    /// Any other output of the graph.
    Port(PortId),
    /// A component's stats (every component, built-in or not, publishes them at the end).
    Stats,
    /// A component's metrics sample (`<component>/metrics`, once a second): recorded on the
    /// one channel [`lida_metrics::METRICS_TOPIC`].
    Metrics,
    /// A key of this run that the graph does not name: recorded with an "object" schema.
    Other,
    /// Not a key of this run: another run's, or not `lida/<run>/<component>/<port>` at all.
    Foreign,
}

/// The keys of one run, decoded against its graph.
#[derive(Clone, Debug)]
pub struct Routes {
    graph: Arc<Graph>,
    run_id: String,
    /// `lida/<run>/`.
    prefix: String,
}

impl Routes {
    /// The routes of run `run_id` with component graph `graph`.
    pub fn new(run_id: &str, graph: Arc<Graph>) -> Self {
        Self {
            graph,
            run_id: run_id.to_owned(),
            prefix: format!("{ROOT}/{run_id}/"),
        }
    }

    /// The run's graph.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The key `lida/<run>/<component>/<port>`.
    pub fn key(&self, component: &str, port: &str) -> String {
        format!("{}{component}/{port}", self.prefix)
    }

    /// The key of the environment's port `spec` (under the environment's name in the graph).
    pub fn environment_key(&self, spec: &lida_graph::PortSpec) -> String {
        self.key(self.graph.environment_name(), spec.name)
    }

    /// The `<component>` and `<port>` of a key of this run (the port may hold further `/`).
    pub fn split<'k>(&self, key: &'k str) -> Option<(&'k str, &'k str)> {
        let (component, port) = key.strip_prefix(&self.prefix)?.split_once('/')?;
        (!component.is_empty() && !port.is_empty()).then_some((component, port))
    }

    /// Decodes `key`.
    pub fn route(&self, key: &str) -> Route {
        if key == lida_metrics::METRICS_TOPIC {
            return Route::Metrics;
        }
        let Some((component, port)) = self.split(key) else {
            return Route::Foreign;
        };
        if component == CONTROL {
            return if port == REWIND {
                Route::Rewind
            } else {
                Route::Control
            };
        }
        if port == ports::STATS_PORT {
            return Route::Stats;
        }
        if port == lida_metrics::METRICS_PORT {
            return Route::Metrics;
        }
        let graph = &self.graph;
        let Some(instance) = graph.instances.iter().position(|i| i.name == component) else {
            return Route::Other;
        };
        let Some(output) = graph.instances[instance]
            .outputs
            .iter()
            .position(|o| o.port == port)
        else {
            return Route::Other;
        };
        let spec = graph.instances[instance]
            .kind()
            .filter(|k| k.owns_time())
            .and_then(|k| k.port(Direction::Output, port));
        match spec.copied() {
            Some(ports::ENVIRONMENT_FRAME) => Route::Frame,
            Some(ports::ENVIRONMENT_SUBSTEPS) => Route::Substeps,
            Some(ports::ENVIRONMENT_REPORT) => Route::Report,
            _ => Route::Port(PortId { instance, output }),
        }
    }

    /// The output `id` names, as `component/port`.
    pub fn port_ref(&self, id: PortId) -> Option<PortRef> {
        let instance = self.graph.instances.get(id.instance)?;
        Some(PortRef {
            component: instance.name.clone(),
            port: instance.outputs.get(id.output)?.port.clone(),
        })
    }

    /// (schema name, JSON schema) of the channel `key`, which routes to `route`: the type of
    /// its port in the graph (an external's from its declared schema file), or an object for
    /// keys the graph does not name.
    pub fn schema(&self, key: &str, route: Route) -> (String, String) {
        match route {
            Route::Frame => schemas::schema_of(MessageType::SensorFrame),
            Route::Substeps => schemas::schema_of(MessageType::SubstepFrame),
            Route::Report => schemas::schema_of(MessageType::RunReport),
            Route::Stats => schemas::schema_of(MessageType::NodeStats),
            Route::Metrics => schemas::metrics(),
            Route::Port(id) => self.port_schema(id),
            Route::Control | Route::Rewind | Route::Other | Route::Foreign => {
                let (component, port) = self.split(key).unwrap_or(("?", "?"));
                schemas::object(format!("lida.{component}.{port}"))
            }
        }
    }

    fn port_schema(&self, id: PortId) -> (String, String) {
        let instance = &self.graph.instances[id.instance];
        let output = &instance.outputs[id.output];
        if let Role::External(_) = instance.role {
            match lida_config::external_schema(&self.graph, &instance.name, &output.port) {
                Some(schema) => return schema,
                None => tracing::warn!(
                    "{}/{}: its declared schema file cannot be read; recorded with its type's",
                    instance.name,
                    output.port
                ),
            }
        }
        match &output.message {
            lida_graph::PortType::Builtin(message) => schemas::schema_of(*message),
            lida_graph::PortType::Custom(name) => {
                schemas::object(format!("{}.{name}", instance.name))
            }
        }
    }

    /// The run id.
    pub fn run_id(&self) -> &str {
        &self.run_id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn routes(graph: &str) -> Routes {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let graph = lida_config::load_graph(root.join(graph)).unwrap().config;
        Routes::new("r1", Arc::new(graph))
    }

    fn port(routes: &Routes, key: &str) -> Option<String> {
        match routes.route(key) {
            Route::Port(id) => routes.port_ref(id).map(|p| p.to_string()),
            _ => None,
        }
    }

    #[test]
    fn each_kind_of_key_routes_once_and_garbage_is_foreign() {
        let r = routes("agent_configs/graphs/lida_cycle.toml");
        assert_eq!(r.route("lida/r1/control/start"), Route::Control);
        assert_eq!(r.route("lida/r1/control/stop"), Route::Control);
        assert_eq!(r.route("lida/r1/control/rewind"), Route::Rewind);
        assert_eq!(r.route("lida/r1/environment/substeps"), Route::Substeps);
        assert_eq!(r.route("lida/r1/environment/frame"), Route::Frame);
        assert_eq!(r.route("lida/r1/environment/report"), Route::Report);
        assert_eq!(r.route("lida/r1/pam/stats"), Route::Stats);
        assert_eq!(r.route("lida/r1/my_external/stats"), Route::Stats);
        assert_eq!(r.route("lida/r1/pam/metrics"), Route::Metrics);
        assert_eq!(r.route(lida_metrics::METRICS_TOPIC), Route::Metrics);
        assert_eq!(
            port(&r, "lida/r1/environment/trial").as_deref(),
            Some("environment/trial")
        );
        assert_eq!(
            port(&r, "lida/r1/pam/percept").as_deref(),
            Some("pam/percept")
        );
        assert_eq!(
            port(&r, "lida/r1/sms/output").as_deref(),
            Some("sms/output")
        );
        // Of this run, but no port of the graph: recorded as they are.
        for key in [
            "lida/r1/pam/frame",
            "lida/r1/nobody/percept",
            "lida/r1/foxglove/scene",
            "lida/r1/pam/percept/extra",
        ] {
            assert_eq!(r.route(key), Route::Other, "{key}");
        }
        // Another run's keys, and garbage: not this run's.
        for key in [
            "lida/r2/environment/frame",
            "lida/r12/environment/frame",
            "lida/r1",
            "lida/r1/",
            "lida/r1/environment",
            "lida/r1//frame",
            "lida/r1/environment/",
            "other/r1/environment/frame",
            "",
            "\u{0}garbage\u{ff}",
        ] {
            assert_eq!(r.route(key), Route::Foreign, "{key:?}");
        }
    }

    #[test]
    fn a_renamed_environment_routes_by_its_kind_not_its_name() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../agent_configs/graphs/lida_cycle.toml"),
        )
        .unwrap()
        .replace("name = \"environment\"", "name = \"world\"")
        .replace("\"environment/frame\"", "\"world/frame\"");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("renamed.toml");
        std::fs::write(&path, text).unwrap();
        let graph = lida_config::load_graph(&path).unwrap().config;
        let r = Routes::new("r1", Arc::new(graph));
        assert_eq!(r.route("lida/r1/world/frame"), Route::Frame);
        assert_eq!(r.route("lida/r1/world/substeps"), Route::Substeps);
        assert_eq!(r.route("lida/r1/world/report"), Route::Report);
        assert_eq!(r.route("lida/r1/environment/frame"), Route::Other);
        assert_eq!(
            r.environment_key(&ports::ENVIRONMENT_FRAME),
            "lida/r1/world/frame"
        );
        let key = "lida/r1/world/frame";
        assert_eq!(r.schema(key, r.route(key)).0, "lida.SensorFrame");
    }

    #[test]
    fn an_external_port_has_its_declared_schema_file_not_its_types() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let schemas = root.join("tools/components/schemas");
        let dir = tempfile::tempdir().unwrap();
        let declared = r#"{"title": "declared by the test", "type": "object"}"#;
        std::fs::write(dir.path().join("mine.json"), declared).unwrap();
        let text = std::fs::read_to_string(root.join("agent_configs/graphs/python_attention.toml"))
            .unwrap()
            .replace("../../tools/components/schemas/coalition.json", "mine.json")
            .replace(
                "../../tools/components/schemas",
                &schemas.display().to_string(),
            );
        let path = dir.path().join("graph.toml");
        std::fs::write(&path, text).unwrap();
        let graph = lida_config::load_graph(&path).unwrap().config;
        let r = Routes::new("r1", Arc::new(graph));
        let key = "lida/r1/attention/coalition";
        assert_eq!(
            r.schema(key, r.route(key)),
            ("lida.Coalition".to_owned(), declared.to_owned())
        );
    }

    #[test]
    fn an_external_port_has_its_declared_schema_file() {
        let r = routes("agent_configs/graphs/python_attention.toml");
        let key = "lida/r1/attention/coalition";
        let route = r.route(key);
        assert!(matches!(route, Route::Port(_)), "{route:?}");
        let (name, schema) = r.schema(key, route);
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let file = std::fs::read_to_string(root.join("tools/components/schemas/coalition.json"));
        assert_eq!(name, "lida.Coalition");
        assert_eq!(schema, file.unwrap());
        // A built-in port of the same graph keeps its generated schema.
        let key = "lida/r1/csm/situation";
        let (name, schema) = r.schema(key, r.route(key));
        assert_eq!((name, schema), schemas::schema_of(MessageType::Situation));
    }
}
