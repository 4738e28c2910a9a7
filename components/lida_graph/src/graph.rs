//! A resolved graph: every instance with its role (a built-in kind or an external command),
//! its inputs resolved to the outputs that feed them, and the message type of every port.
//! [`Graph::resolve`] is the validation: what it returns is used without further checks.

use crate::decl::{ComponentDecl, EXTERNAL, GraphDecl, InputDecl, ParamsDecl};
use crate::ports::{ComponentKind, Direction, MessageType};
use lida_core::InvalidConfig;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The `<component>` of the runtime's control keys (`lida/<run>/control/<what>`: start, stop).
pub const CONTROL: &str = "control";
/// The `<what>` of the control key that marks a rewind (`lida/<run>/control/rewind`: a
/// restarted run goes on from the start of a trial).
pub const REWIND: &str = "rewind";
/// The `<what>` of the control key on which a launched recorder acknowledges a rewind
/// (`lida/<run>/control/rewound`, JSON naming the trial rewound to): it has written what the dead run left and
/// dropped the part rewound, so the launcher may clean up and start the new nodes.
pub const REWOUND: &str = "rewound";
/// The `<component>` under which recorders once drew Foxglove's channels
/// (`lida/<run>/foxglove/..`; they are `/lida/..` topics now): still no component's name.
pub const FOXGLOVE: &str = "foxglove";

/// The environment's name when a graph has none (normally unreachable: a graph has one).
const ENVIRONMENT: &str = "environment";
/// The learner's name when nothing is wired to the environment's motor input.
const LEARNER: &str = "sms";

/// Names a component may not take: they are keys of the runtime itself.
pub const RESERVED_NAMES: &[&str] = &[CONTROL, "launcher", "recorder", "viewer", "alive", FOXGLOVE];

/// The type on a port: one of the table's, or an external component's own.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum PortType {
    /// A built-in message type.
    Builtin(MessageType),
    /// A type named by an external component (only other externals can read it).
    Custom(String),
}

impl PortType {
    fn named(name: &str) -> Self {
        MessageType::from_name(name)
            .map_or_else(|| PortType::Custom(name.to_owned()), Self::Builtin)
    }

    /// Its name.
    pub fn name(&self) -> &str {
        match self {
            PortType::Builtin(t) => t.name(),
            PortType::Custom(name) => name,
        }
    }
}

/// An output of some instance: `"<component>/<port>"`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PortRef {
    /// The instance.
    pub component: String,
    /// Its output port.
    pub port: String,
}

impl std::fmt::Display for PortRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.component, self.port)
    }
}

/// An instance's input, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// The port's name.
    pub port: String,
    /// The output wired to it.
    pub from: PortRef,
    /// Its type (the same as `from`'s).
    pub message: PortType,
    /// Its JSON Schema file (externals only).
    pub schema: Option<PathBuf>,
}

/// An instance's output.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// The port's name.
    pub port: String,
    /// Its type.
    pub message: PortType,
    /// Its JSON Schema file (externals only; built-in types have generated schemas).
    pub schema: Option<PathBuf>,
    /// One message per cycle in lockstep (externals: always).
    pub per_cycle: bool,
}

/// How an instance is run.
#[derive(Clone, Debug, PartialEq)]
pub enum Role {
    /// A built-in module, run by `lida node` or in process.
    Builtin(ComponentKind),
    /// A process of its own, in any language.
    External(External),
}

/// An external component: the command that starts it.
#[derive(Clone, Debug, PartialEq)]
pub struct External {
    /// Program and arguments.
    pub command: Vec<String>,
    /// The folder it runs in: the graph file's.
    pub dir: PathBuf,
}

/// Where a built-in instance's parameters come from.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Params {
    /// The agent's section of its kind (as a graph without `params` says).
    #[default]
    Kind,
    /// Given in the graph (`params = { ... }`): the fields of its kind's section.
    Inline(serde_json::Map<String, serde_json::Value>),
    /// The agent file's section of this name (`params = "stuck_attention"`).
    Section(String),
}

/// One component of a graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// Its name (the `<component>` of its keys).
    pub name: String,
    /// Built-in or external.
    pub role: Role,
    /// Its parameters (built-in modules only).
    pub params: Params,
    /// Its inputs (a built-in's in its adapter's order).
    pub inputs: Vec<Input>,
    /// Its outputs.
    pub outputs: Vec<Output>,
}

impl Instance {
    /// Its built-in kind, if it has one.
    pub fn kind(&self) -> Option<ComponentKind> {
        match self.role {
            Role::Builtin(kind) => Some(kind),
            Role::External(_) => None,
        }
    }

    /// Its output called `port`.
    pub fn output(&self, port: &str) -> Option<&Output> {
        self.outputs.iter().find(|o| o.port == port)
    }
}

/// A resolved, valid graph.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Graph {
    /// What it is, in a sentence.
    pub description: Option<String>,
    /// Its instances, in the file's order.
    pub instances: Vec<Instance>,
}

impl Graph {
    /// Checks `decl` and resolves every name in it; `dir` is the graph file's folder (where
    /// external commands run and schema paths start). Errors name the field.
    pub fn resolve(decl: &GraphDecl, dir: &std::path::Path) -> Result<Self, InvalidConfig> {
        let mut instances = Vec::with_capacity(decl.components.len());
        for (i, c) in decl.components.iter().enumerate() {
            check_name(decl, i)?;
            let instance = declare(c, i, dir)?;
            let owns_time = |j: &Instance| j.kind().is_some_and(ComponentKind::owns_time);
            if owns_time(&instance) && instances.iter().any(owns_time) {
                return Err(InvalidConfig::new(
                    format!("component[{i}].kind"),
                    format!(
                        "a second `{}`: a graph has one environment, which owns time",
                        c.kind
                    ),
                ));
            }
            instances.push(instance);
        }
        let mut graph = Graph {
            description: decl.description.clone(),
            instances,
        };
        for (i, c) in decl.components.iter().enumerate() {
            graph.check_inputs(c, i)?;
        }
        graph.wire(decl)?;
        graph.check_environment()?;
        graph.check_loop()?;
        Ok(graph)
    }

    /// The instance called `name`.
    pub fn instance(&self, name: &str) -> Option<&Instance> {
        self.instances.iter().find(|i| i.name == name)
    }

    /// The instance of built-in `kind` (at most one per graph).
    pub fn of_kind(&self, kind: ComponentKind) -> Option<&Instance> {
        self.instances.iter().find(|i| i.kind() == Some(kind))
    }

    /// The name of the instance of `kind`, or the kind's own name if the graph has none.
    pub fn name_of(&self, kind: ComponentKind) -> &str {
        self.of_kind(kind).map_or(kind.name(), |i| i.name.as_str())
    }

    /// The components competing in a fan-in (the attention codelets whose coalitions the
    /// Global Workspace reads, in its order) when more than one does; none otherwise.
    pub fn competitors(&self) -> Vec<String> {
        self.instances
            .iter()
            .filter_map(|i| {
                let kind = i.kind()?;
                let fan_in = kind.inputs().find(|p| p.fan_in)?;
                let sources: Vec<String> = i
                    .inputs
                    .iter()
                    .filter(|input| input.port == fan_in.name)
                    .map(|input| input.from.component.clone())
                    .collect();
                (sources.len() > 1).then_some(sources)
            })
            .next()
            .unwrap_or_default()
    }

    /// The instance that owns time: it stamps every cycle and closes the loop.
    pub fn environment(&self) -> Option<&Instance> {
        self.instances
            .iter()
            .find(|i| i.kind().is_some_and(ComponentKind::owns_time))
    }

    /// The environment's instance name (`environment` if the graph has none).
    pub fn environment_name(&self) -> &str {
        self.environment().map_or(ENVIRONMENT, |i| i.name.as_str())
    }

    /// The name of the component wired to the environment's motor input (the SMS in the
    /// paper's graph): the one whose output closes the cycle, learns and takes live
    /// learning-rate switches (`sms` if nothing is wired there).
    pub fn learner_name(&self) -> &str {
        self.command_source()
            .map_or(LEARNER, |p| p.component.as_str())
    }

    /// Every instance's name.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.instances.iter().map(|i| i.name.as_str())
    }

    /// The instances that read `from`, each with the index of the input it arrives on.
    pub fn consumers<'a>(
        &'a self,
        from: &'a PortRef,
    ) -> impl Iterator<Item = (&'a Instance, usize)> + 'a {
        self.instances.iter().flat_map(move |instance| {
            instance
                .inputs
                .iter()
                .enumerate()
                .filter(move |(_, input)| input.from == *from)
                .map(move |(index, _)| (instance, index))
        })
    }

    /// The output `from` refers to.
    pub fn output(&self, from: &PortRef) -> Option<&Output> {
        self.instance(&from.component)?.output(&from.port)
    }

    /// The external components.
    pub fn externals(&self) -> impl Iterator<Item = (&Instance, &External)> {
        self.instances.iter().filter_map(|i| match &i.role {
            Role::External(e) => Some((i, e)),
            Role::Builtin(_) => None,
        })
    }

    /// The output wired to the environment's motor-command input: the port whose messages
    /// carry each cycle's command and reward.
    pub fn command_source(&self) -> Option<&PortRef> {
        let environment = self.environment()?;
        Some(&environment.inputs.first()?.from)
    }

    fn check_inputs(&self, c: &ComponentDecl, i: usize) -> Result<(), InvalidConfig> {
        let Some(kind) = ComponentKind::from_name(&c.kind) else {
            return Ok(());
        };
        for port in c.inputs.keys() {
            if kind.port(Direction::Input, port).is_none() {
                let known = kind.inputs().map(|p| p.name);
                let path = format!("component[{i}].inputs.{port}");
                return Err(unknown_port(path, Direction::Input, port, &c.kind, known));
            }
        }
        for spec in kind.inputs() {
            if !c.inputs.contains_key(spec.name) {
                return Err(InvalidConfig::new(
                    format!("component[{i}].inputs"),
                    format!(
                        "input `{}` of `{}` is not wired (give it as {} = \"<component>/<port>\")",
                        spec.name, c.name, spec.name
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Resolves every input's source, checking it exists and has the input's type.
    fn wire(&mut self, decl: &GraphDecl) -> Result<(), InvalidConfig> {
        for (i, c) in decl.components.iter().enumerate() {
            let mut inputs = Vec::with_capacity(c.inputs.len());
            let order: Vec<&str> = match ComponentKind::from_name(&c.kind) {
                Some(kind) => kind.inputs().map(|p| p.name).collect(),
                None => c.inputs.keys().map(String::as_str).collect(),
            };
            for port in order {
                let path = format!("component[{i}].inputs.{port}");
                let declared = match &c.inputs[port] {
                    InputDecl::Declared(d) => Some(d),
                    _ => None,
                };
                for (path, from) in self.sources_of(c, i, port, path)? {
                    let from = self.source(&path, from)?;
                    let message = self.expected_type(&self.instances[i], port, declared);
                    let found = self.output(&from).map(|o| o.message.clone());
                    if found.as_ref() != Some(&message) {
                        return Err(InvalidConfig::new(
                            path,
                            format!(
                                "type mismatch: `{from}` publishes {}, but `{}`'s input `{port}` takes {}",
                                found.as_ref().map_or("nothing", PortType::name),
                                c.name,
                                message.name()
                            ),
                        ));
                    }
                    if inputs
                        .iter()
                        .any(|i: &Input| i.port == port && i.from == from)
                    {
                        return Err(InvalidConfig::new(
                            path,
                            format!("`{from}` is wired to `{}`'s input `{port}` twice", c.name),
                        ));
                    }
                    let schema = declared.map(|d| d.schema.clone());
                    inputs.push(Input {
                        port: port.to_owned(),
                        from,
                        message,
                        schema,
                    });
                }
            }
            self.instances[i].inputs = inputs;
        }
        Ok(())
    }

    /// The sources written for input `port` of component `c` (the `i`-th), each with the
    /// path of its field: one, or a list for an input that takes many (fan-in).
    fn sources_of<'d>(
        &self,
        c: &'d ComponentDecl,
        i: usize,
        port: &str,
        path: String,
    ) -> Result<Vec<(String, &'d str)>, InvalidConfig> {
        match &c.inputs[port] {
            InputDecl::Wire(from) => Ok(vec![(path, from.as_str())]),
            InputDecl::Declared(d) => Ok(vec![(path, d.from.as_str())]),
            InputDecl::Many(list) => {
                let fan_in = self.instances[i]
                    .kind()
                    .and_then(|k| k.port(Direction::Input, port))
                    .is_some_and(|spec| spec.fan_in);
                if !fan_in {
                    return Err(InvalidConfig::new(
                        path,
                        format!(
                            "input `{port}` of `{}` takes one source: wire it as \"<component>/<port>\", not a list",
                            c.name
                        ),
                    ));
                }
                if list.is_empty() {
                    return Err(InvalidConfig::new(
                        path,
                        format!("input `{port}` of `{}` lists no source", c.name),
                    ));
                }
                Ok(list
                    .iter()
                    .enumerate()
                    .map(|(j, from)| (format!("{path}[{j}]"), from.as_str()))
                    .collect())
            }
        }
    }

    fn expected_type(
        &self,
        instance: &Instance,
        port: &str,
        declared: Option<&crate::decl::DeclaredInput>,
    ) -> PortType {
        match (instance.kind(), declared) {
            (_, Some(d)) => PortType::named(&d.message),
            (Some(kind), None) => kind
                .port(Direction::Input, port)
                .map_or(PortType::Custom(String::new()), |p| {
                    PortType::Builtin(p.message)
                }),
            (None, None) => PortType::Custom(String::new()),
        }
    }

    /// Parses `"<component>/<port>"` at `path` into an existing output.
    fn source(&self, path: &str, text: &str) -> Result<PortRef, InvalidConfig> {
        let Some((component, port)) = text.split_once('/') else {
            return Err(InvalidConfig::new(
                path,
                format!("`{text}` is not \"<component>/<port>\""),
            ));
        };
        let Some(instance) = self.instance(component) else {
            return Err(InvalidConfig::unknown(
                path,
                "component",
                component,
                self.names(),
            ));
        };
        if instance.output(port).is_none() {
            let known = instance.outputs.iter().map(|o| o.port.as_str());
            return Err(unknown_port(
                path,
                Direction::Output,
                port,
                component,
                known,
            ));
        }
        Ok(PortRef {
            component: component.to_owned(),
            port: port.to_owned(),
        })
    }

    fn check_environment(&self) -> Result<(), InvalidConfig> {
        if self.environment().is_none() {
            return Err(InvalidConfig::new(
                "component",
                "the graph has no `environment`: it owns time and closes the loop",
            ));
        }
        Ok(())
    }

    /// Every loop passes through the environment: without its inputs the graph is acyclic.
    fn check_loop(&self) -> Result<(), InvalidConfig> {
        let index: BTreeMap<&str, usize> = self.names().enumerate().map(|(i, n)| (n, i)).collect();
        // 0: not visited, 1: on the path, 2: done.
        let mut state = vec![0u8; self.instances.len()];
        for start in 0..self.instances.len() {
            if let Some(i) = self.find_cycle(start, &index, &mut state) {
                return Err(InvalidConfig::new(
                    format!("component[{i}].inputs"),
                    format!(
                        "`{}` is on a loop that does not pass through the environment",
                        self.instances[i].name
                    ),
                ));
            }
        }
        Ok(())
    }

    fn find_cycle(
        &self,
        at: usize,
        index: &BTreeMap<&str, usize>,
        state: &mut [u8],
    ) -> Option<usize> {
        match state[at] {
            1 => return Some(at),
            2 => return None,
            _ => {}
        }
        if self.instances[at]
            .kind()
            .is_some_and(ComponentKind::owns_time)
        {
            state[at] = 2;
            return None;
        }
        state[at] = 1;
        for input in &self.instances[at].inputs {
            let from = index[input.from.component.as_str()];
            if let Some(i) = self.find_cycle(from, index, state) {
                return Some(i);
            }
        }
        state[at] = 2;
        None
    }
}

/// "unknown `direction` port `port` of `component`", with the ports it has.
fn unknown_port<'a>(
    path: impl Into<String>,
    direction: Direction,
    port: &str,
    component: &str,
    known: impl IntoIterator<Item = &'a str>,
) -> InvalidConfig {
    let known: Vec<&str> = known.into_iter().collect();
    InvalidConfig {
        message: format!(
            "unknown {} port `{port}` of `{component}` (it has: {})",
            direction.name(),
            known.join(", ")
        ),
        ..InvalidConfig::unknown(path, "", port, known)
    }
}

fn check_name(decl: &GraphDecl, i: usize) -> Result<(), InvalidConfig> {
    let name = &decl.components[i].name;
    let path = format!("component[{i}].name");
    let valid = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if !valid {
        return Err(InvalidConfig::new(
            path,
            format!("`{name}` is not a component name: use letters, digits, `_` and `-`"),
        ));
    }
    if RESERVED_NAMES.contains(&name.as_str()) {
        return Err(InvalidConfig::new(
            path,
            format!("`{name}` is reserved for the runtime's own keys"),
        ));
    }
    if decl.components[..i].iter().any(|c| c.name == *name) {
        return Err(InvalidConfig::new(
            path,
            format!("`{name}` is declared twice"),
        ));
    }
    Ok(())
}

/// The instance `c` declares, its inputs still unresolved.
fn declare(c: &ComponentDecl, i: usize, dir: &std::path::Path) -> Result<Instance, InvalidConfig> {
    if c.kind == EXTERNAL {
        return declare_external(c, i, dir);
    }
    let Some(kind) = ComponentKind::from_name(&c.kind) else {
        let known = ComponentKind::names().chain([EXTERNAL]);
        return Err(InvalidConfig::unknown(
            format!("component[{i}].kind"),
            "component kind",
            &c.kind,
            known,
        ));
    };
    for (field, empty) in [
        ("command", c.command.is_empty()),
        ("outputs", c.outputs.is_empty()),
    ] {
        if !empty {
            return Err(InvalidConfig::new(
                format!("component[{i}].{field}"),
                format!(
                    "only an external component declares `{field}`; `{}`'s are built in",
                    c.kind
                ),
            ));
        }
    }
    if let Some((port, _)) = c
        .inputs
        .iter()
        .find(|(_, d)| matches!(d, InputDecl::Declared(_)))
    {
        return Err(InvalidConfig::new(
            format!("component[{i}].inputs.{port}"),
            "a built-in component's input is wired as \"<component>/<port>\"",
        ));
    }
    let params = match &c.params {
        None => Params::Kind,
        Some(_) if kind.owns_time() => {
            return Err(InvalidConfig::new(
                format!("component[{i}].params"),
                "the environment takes no `params`: it is built from the world file",
            ));
        }
        Some(ParamsDecl::Inline(fields)) => Params::Inline(fields.clone()),
        Some(ParamsDecl::Section(name)) => Params::Section(name.clone()),
    };
    let outputs = kind
        .outputs()
        .map(|p| Output {
            port: p.name.to_owned(),
            message: PortType::Builtin(p.message),
            schema: None,
            per_cycle: p.per_cycle,
        })
        .collect();
    Ok(Instance {
        name: c.name.clone(),
        role: Role::Builtin(kind),
        params,
        inputs: Vec::new(),
        outputs,
    })
}

fn declare_external(
    c: &ComponentDecl,
    i: usize,
    dir: &std::path::Path,
) -> Result<Instance, InvalidConfig> {
    if c.command.is_empty() || c.command[0].is_empty() {
        return Err(InvalidConfig::new(
            format!("component[{i}].command"),
            "an external component needs the command that starts it, e.g. [\"python3\", \"my_component.py\"]",
        ));
    }
    if c.params.is_some() {
        return Err(InvalidConfig::new(
            format!("component[{i}].params"),
            "an external component takes no `params`: it reads LIDA_AGENT_JSON",
        ));
    }
    if let Some((port, _)) = c
        .inputs
        .iter()
        .find(|(_, d)| matches!(d, InputDecl::Wire(_) | InputDecl::Many(_)))
    {
        return Err(InvalidConfig::new(
            format!("component[{i}].inputs.{port}"),
            "an external component's input gives its type and schema: { from = \"<component>/<port>\", type = \"...\", schema = \"file.json\" }",
        ));
    }
    let outputs = c
        .outputs
        .iter()
        .map(|(port, d)| Output {
            port: port.clone(),
            message: PortType::named(&d.message),
            schema: Some(d.schema.clone()),
            per_cycle: true,
        })
        .collect();
    Ok(Instance {
        name: c.name.clone(),
        role: Role::External(External {
            command: c.command.clone(),
            dir: dir.to_owned(),
        }),
        params: Params::Kind,
        inputs: Vec::new(),
        outputs,
    })
}
