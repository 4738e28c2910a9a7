use super::*;
use lida_core::config::WorldConfig;
use lida_sms::PolicyRegistry;
use std::path::Path;

fn configs() -> (AgentConfig, WorldConfig, Graph) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let (agent, world) = lida_config::load_pair(
        root.join("agent_configs/dynamic.toml"),
        root.join("world_configs/paper_arena.toml"),
    )
    .unwrap();
    (
        agent.config,
        world.config,
        lida_config::default_graph().config,
    )
}

fn request(instance: &str, field: &str, value: Value) -> ParamRequest {
    ParamRequest {
        instance: instance.into(),
        field: field.into(),
        value,
        request: Some("r1".into()),
    }
}

fn stamp(trial: u32, step: u32) -> Stamp {
    Stamp {
        trial,
        step,
        ..Stamp::default()
    }
}

#[test]
fn a_change_is_checked_as_at_load_and_names_the_field() {
    let (agent, world, graph) = configs();
    let policies = PolicyRegistry::with_builtins();
    let ctx = BuildContext::new(&agent, &world, 5, &policies).unwrap();
    let mut retuner = Retuner::new(&graph);
    let ask = |r: &mut Retuner, field: &str, value: Value| {
        r.ask(request("attention", field, value), &ctx, None)
    };
    let e = ask(&mut retuner, "base_activaton", 0.2.into()).unwrap_err();
    assert_eq!(e.path, "attention.base_activaton");
    assert!(
        e.candidates.contains(&"base_activation".to_owned()),
        "{e:?}"
    );
    let e = ask(&mut retuner, "base_activation", (-1.0).into()).unwrap_err();
    assert_eq!(e.path, "attention.base_activation", "{e}");
    let e = ask(&mut retuner, "base_activation", "high".into()).unwrap_err();
    assert_eq!(e.path, "attention.base_activation", "{e}");
    let e = retuner
        .ask(
            request("atention", "base_activation", 0.2.into()),
            &ctx,
            None,
        )
        .unwrap_err();
    assert!(e.candidates.contains(&"attention".to_owned()), "{e:?}");
    let e = retuner
        .ask(request("environment", "x", 0.2.into()), &ctx, None)
        .unwrap_err();
    assert_eq!(e.path, "environment.x", "{e}");
    // Nothing refused changed anything.
    assert!(retuner.is_idle());
    assert_eq!(retuner.graph(), &graph);
    assert_eq!(
        retuner.params("attention", &agent).unwrap()["base_activation"],
        Value::from(agent.attention.base_activation)
    );
}

/// The module of `name` in `graph`, built.
fn module(graph: &Graph, ctx: &BuildContext<'_>, name: &str) -> Box<dyn Module> {
    let index = graph.instances.iter().position(|i| i.name == name).unwrap();
    registry::build(graph, index, ctx).unwrap()
}

#[test]
fn a_stateless_kind_changes_at_the_next_cycle_a_stateful_one_at_the_next_trial() {
    let (agent, world, graph) = configs();
    let policies = PolicyRegistry::with_builtins();
    let ctx = BuildContext::new(&agent, &world, 5, &policies).unwrap();
    let mut retuner = Retuner::new(&graph);
    retuner
        .ask(
            request("attention", "base_activation", 0.25.into()),
            &ctx,
            None,
        )
        .unwrap();
    let threshold = agent.global_workspace.activation_threshold + 0.125;
    retuner
        .ask(
            request("global_workspace", "activation_threshold", threshold.into()),
            &ctx,
            None,
        )
        .unwrap();
    assert_eq!(
        retuner.params("attention", &agent).unwrap()["base_activation"],
        0.25
    );
    let mut attention = module(&graph, &ctx, "attention");
    let mut workspace = module(&graph, &ctx, "global_workspace");
    let before = format!("{workspace:?}");
    let due = retuner.due(&stamp(0, 7));
    assert_eq!(due.len(), 1, "{due:?}");
    let made = due
        .into_iter()
        .next()
        .unwrap()
        .install(&mut attention)
        .unwrap();
    assert_eq!((made.trial, made.step), (0, 7));
    assert_eq!(made.describe(), "attention.base_activation = 0.25");
    assert_eq!(made.request.as_deref(), Some("r1"));
    assert!(format!("{attention:?}").contains("base_activation: 0.25"));
    assert!(
        retuner.due(&stamp(0, 8)).is_empty(),
        "the workspace waits for the trial"
    );
    let due = retuner.due(&stamp(1, 0));
    assert_eq!(due.len(), 1, "{due:?}");
    let made = due
        .into_iter()
        .next()
        .unwrap()
        .install(&mut workspace)
        .unwrap();
    assert_eq!(
        (made.instance.as_str(), made.trial, made.step),
        ("global_workspace", 1, 0)
    );
    assert_ne!(format!("{workspace:?}"), before);
    assert!(retuner.is_idle());
}

#[test]
fn a_replayed_change_applies_exactly_at_its_stamp() {
    let (agent, world, graph) = configs();
    let policies = PolicyRegistry::with_builtins();
    let ctx = BuildContext::new(&agent, &world, 5, &policies).unwrap();
    let mut retuner = Retuner::new(&graph);
    retuner
        .ask(
            request("attention", "base_activation", 0.0.into()),
            &ctx,
            Some((2, 30)),
        )
        .unwrap();
    for at in [stamp(0, 0), stamp(2, 29), stamp(2, 31)] {
        assert!(retuner.due(&at).is_empty());
    }
    assert_eq!(retuner.due(&stamp(2, 30)).len(), 1);
}
