//! The high-rate frame stream between the environment and Sensory Memory. On one host the
//! frames travel over iceoryx2 shared memory (fixed-size `RawFrame`s: one per physics substep,
//! then the cycle's sensory frame); across hosts the cycle frame goes over Zenoh as JSON and the
//! substep frames as `RawFrame` bytes on `environment/substeps`. The placement decides.

use lida_core::{BitSet, Pose2, RunId, SensorFrame, Stamp, Stamped, SubstepFrame};
use lida_transport::frames::{FLAG_CLOSING, FLAG_CYCLE, MAX_BOXES, MAX_RANGES, RawFrame};

/// How frames reach Sensory Memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FramesMode {
    /// iceoryx2 shared memory (environment and Sensory Memory on one host).
    Shm,
    /// Zenoh (any placement).
    Zenoh,
}

impl FramesMode {
    /// Parses `shm` or `zenoh`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "shm" => Some(Self::Shm),
            "zenoh" => Some(Self::Zenoh),
            _ => None,
        }
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Shm => "shm",
            Self::Zenoh => "zenoh",
        }
    }
}

fn pose(p: Pose2) -> [f64; 3] {
    [p.x, p.y, p.heading]
}

/// The raw frame of a substep: poses only.
pub fn substep_frame(stamp: &Stamp, substep: u32, robot: Pose2, boxes: &[Pose2]) -> RawFrame {
    let mut f = RawFrame::zeroed();
    f.trial = stamp.trial;
    f.step = stamp.step;
    f.substep = substep;
    f.virtual_ns = stamp.virtual_ns;
    f.robot = pose(robot);
    f.box_count = boxes.len().min(MAX_BOXES) as u32;
    for (slot, b) in f.boxes.iter_mut().zip(boxes) {
        *slot = pose(*b);
    }
    f.ranges = [f64::NAN; MAX_RANGES];
    f
}

/// The raw form of a cycle's sensory frame (exact: every f64 is carried as is).
pub fn cycle_frame(stamped: &Stamped<SensorFrame>) -> RawFrame {
    let frame = &stamped.body;
    let mut f = substep_frame(&stamped.stamp, 0, frame.robot, &frame.boxes);
    f.flags = FLAG_CYCLE
        | if stamped.stamp.closing {
            FLAG_CLOSING
        } else {
            0
        };
    f.bits = frame.bits.0;
    f.sensor_count = frame.ranges.len().min(MAX_RANGES) as u32;
    for (slot, r) in f.ranges.iter_mut().zip(&frame.ranges) {
        *slot = r.unwrap_or(f64::NAN);
    }
    f
}

/// The substep frame a raw substep frame carries (as recordings hold it).
pub fn substep_message(raw: &RawFrame, run_id: &RunId) -> Stamped<SubstepFrame> {
    let frame = SubstepFrame {
        substep: raw.substep,
        robot: robot(raw),
        boxes: boxes(raw),
    };
    Stamped::new(stamp(raw, run_id), frame)
}

/// The sensory frame a raw cycle frame carries.
pub fn sensor_frame(raw: &RawFrame, run_id: &RunId) -> Stamped<SensorFrame> {
    let frame = SensorFrame {
        bits: BitSet(raw.bits),
        ranges: raw.ranges[..(raw.sensor_count as usize).min(MAX_RANGES)]
            .iter()
            .map(|r| (!r.is_nan()).then_some(*r))
            .collect(),
        robot: robot(raw),
        boxes: boxes(raw),
    };
    Stamped::new(stamp(raw, run_id), frame)
}

fn stamp(raw: &RawFrame, run_id: &RunId) -> Stamp {
    Stamp {
        run_id: run_id.clone(),
        trial: raw.trial,
        step: raw.step,
        virtual_ns: raw.virtual_ns,
        closing: raw.flags & FLAG_CLOSING != 0,
    }
}

fn from_raw_pose(p: &[f64; 3]) -> Pose2 {
    Pose2 {
        x: p[0],
        y: p[1],
        heading: p[2],
    }
}

fn robot(raw: &RawFrame) -> Pose2 {
    from_raw_pose(&raw.robot)
}

fn boxes(raw: &RawFrame) -> Vec<Pose2> {
    raw.boxes[..(raw.box_count as usize).min(MAX_BOXES)]
        .iter()
        .map(from_raw_pose)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycle_frames_round_trip_exactly() {
        let stamp = Stamp {
            run_id: RunId::new("r"),
            trial: 2,
            step: 500,
            virtual_ns: 7,
            closing: true,
        };
        let frame = SensorFrame {
            bits: BitSet(0b1011),
            ranges: vec![Some(0.123_456_789_012_345_6), None, Some(0.0)],
            robot: Pose2 {
                x: 0.1,
                y: 0.2,
                heading: -3.0,
            },
            boxes: vec![Pose2 {
                x: 0.5,
                y: 0.6,
                heading: 0.1,
            }],
        };
        let frame = Stamped::new(stamp, frame);
        assert_eq!(sensor_frame(&cycle_frame(&frame), &RunId::new("r")), frame);
    }
}
