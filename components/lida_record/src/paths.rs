//! The paths of a recorded run: the robot's and every box's pose at each cycle, per trial,
//! with the world they moved in (what `lida inspect --plot` draws).

use lida_core::config::WorldConfig;
use lida_core::{Pose2, SensorFrame, Stamped};
use std::path::Path;

/// One trial's poses, one per cycle, in cycle order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrialPaths {
    /// The trial (from 0, as in stamps).
    pub trial: u32,
    /// The robot's pose at each cycle.
    pub robot: Vec<Pose2>,
    /// Per box (world order), its pose at each cycle.
    pub boxes: Vec<Vec<Pose2>>,
}

/// A recording's paths.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedPaths {
    /// The run id.
    pub run_id: String,
    /// The world as recorded (its file's values: events and regimes are not applied).
    pub world: WorldConfig,
    /// The trials that have frames, in trial order.
    pub trials: Vec<TrialPaths>,
}

impl RecordedPaths {
    /// Trial `trial`, or `None` if the recording has no frame of it.
    pub fn trial(&self, trial: u32) -> Option<&TrialPaths> {
        self.trials.iter().find(|t| t.trial == trial)
    }
}

/// Reads the environment's frames of the recording at `path` (up to its last whole record,
/// if the recorder did not finish) into paths per trial.
pub fn read_paths(path: &Path) -> Result<RecordedPaths, String> {
    let bytes = crate::readable::read(path)?;
    let (meta, cut) = crate::verify::run_metadata(path, &bytes)?;
    let get = |k: &str| meta.get(k).cloned().unwrap_or_default();
    let world: WorldConfig =
        toml::from_str(&get("world_config")).map_err(|e| format!("recorded world config: {e}"))?;
    let run_id = get("run_id");
    let routes = crate::Routes::new(
        &run_id,
        std::sync::Arc::new(lida_config::default_graph().config),
    );
    let mut trials: Vec<TrialPaths> = Vec::new();
    for message in mcap::MessageStream::new(&bytes).map_err(|e| e.to_string())? {
        let m = match message {
            Ok(m) => m,
            Err(_) if cut.is_some() => break,
            Err(e) => return Err(format!("{}: {e}", path.display())),
        };
        if routes.route(&m.channel.topic) != crate::Route::Frame {
            continue;
        }
        let frame: Stamped<SensorFrame> =
            serde_json::from_slice(&m.data).map_err(|e| format!("frame: {e}"))?;
        let trial = frame.stamp.trial;
        let frame = frame.body;
        if trials.last().is_none_or(|t| t.trial != trial) {
            trials.push(TrialPaths {
                trial,
                robot: Vec::new(),
                boxes: vec![Vec::new(); frame.boxes.len()],
            });
        }
        let Some(current) = trials.last_mut() else {
            continue;
        };
        current.robot.push(frame.robot);
        for (path, pose) in current.boxes.iter_mut().zip(&frame.boxes) {
            path.push(*pose);
        }
    }
    if trials.is_empty() {
        return Err(format!(
            "{}: no environment frames recorded",
            path.display()
        ));
    }
    Ok(RecordedPaths {
        run_id,
        world,
        trials,
    })
}
