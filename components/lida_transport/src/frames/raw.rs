//! The `RawFrame`: a fixed-size, `#[repr(C)]` sensor frame for shared memory, and its
//! little-endian byte form for Zenoh (across hosts).

use super::FrameError;
use iceoryx2::prelude::*;

/// Maximum number of boxes in a [`RawFrame`].
pub const MAX_BOXES: usize = 16;
/// Maximum number of range sensors in a [`RawFrame`].
pub const MAX_RANGES: usize = 31;
/// [`RawFrame::flags`] bit: the end-of-step sensory frame ([`RawFrame::bits`] is valid).
pub const FLAG_CYCLE: u32 = 1;
/// [`RawFrame::flags`] bit: the trial's closing cycle.
pub const FLAG_CLOSING: u32 = 2;

/// First four bytes of [`RawFrame::to_bytes`].
pub const WIRE_MAGIC: [u8; 4] = *b"LIDF";
/// Version of the byte layout of [`RawFrame::to_bytes`] (bytes 4..8, little-endian `u32`).
pub const WIRE_VERSION: u32 = 1;
/// Length in bytes of [`RawFrame::to_bytes`]: an 8-byte header and 696 bytes of fields.
pub const WIRE_SIZE: usize = 8 + 4 * 4 + 2 * 8 + 3 * 8 + 2 * 4 + MAX_BOXES * 3 * 8 + MAX_RANGES * 8;

/// A fixed-size, `#[repr(C)]` sensor frame for shared memory (no padding: 696 bytes).
///
/// Note that `PartialEq` follows `f64`: two frames holding `NaN` ranges are never equal;
/// compare [`RawFrame::to_bytes`] for bit equality.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("lida_transport::frames::RawFrame.v1")]
pub struct RawFrame {
    /// Trial number.
    pub trial: u32,
    /// Step within the trial.
    pub step: u32,
    /// Physics substep within the step.
    pub substep: u32,
    /// [`FLAG_CYCLE`]: the end-of-step sensory frame (`bits` valid);
    /// [`FLAG_CLOSING`]: the trial's closing cycle.
    pub flags: u32,
    /// Virtual (simulated) time in nanoseconds.
    pub virtual_ns: u64,
    /// Sensory bits (valid when [`FLAG_CYCLE`] is set).
    pub bits: u64,
    /// Robot pose: x, y, heading.
    pub robot: [f64; 3],
    /// Number of valid entries in `boxes` (at most [`MAX_BOXES`]).
    pub box_count: u32,
    /// Number of valid entries in `ranges` (at most [`MAX_RANGES`]).
    pub sensor_count: u32,
    /// Box poses: x, y, heading; the first `box_count` are valid.
    pub boxes: [[f64; 3]; MAX_BOXES],
    /// Range readings; the first `sensor_count` are valid; `f64::NAN` = nothing in range.
    pub ranges: [f64; MAX_RANGES],
}

const _: () = assert!(core::mem::size_of::<RawFrame>() + 8 == WIRE_SIZE);

impl Default for RawFrame {
    fn default() -> Self {
        Self::zeroed()
    }
}

impl RawFrame {
    /// A frame with every field zero (counts 0, so no box or range is valid).
    pub fn zeroed() -> Self {
        Self {
            trial: 0,
            step: 0,
            substep: 0,
            flags: 0,
            virtual_ns: 0,
            bits: 0,
            robot: [0.0; 3],
            box_count: 0,
            sensor_count: 0,
            boxes: [[0.0; 3]; MAX_BOXES],
            ranges: [0.0; MAX_RANGES],
        }
    }

    /// The frame as [`WIRE_SIZE`] bytes, for sending over Zenoh across hosts.
    ///
    /// Layout, all little-endian: [`WIRE_MAGIC`] (4 bytes), [`WIRE_VERSION`] (`u32`), then the
    /// fields in declaration order: `trial`, `step`, `substep`, `flags` (`u32` each),
    /// `virtual_ns`, `bits` (`u64`), `robot` (3 × `f64`), `box_count`, `sensor_count` (`u32`),
    /// `boxes` (16 × 3 × `f64`, row by row), `ranges` (31 × `f64`). `f64`s are IEEE-754 bit
    /// patterns, so `NaN` survives the round trip.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(WIRE_SIZE);
        out.extend_from_slice(&WIRE_MAGIC);
        out.extend_from_slice(&WIRE_VERSION.to_le_bytes());
        for v in [self.trial, self.step, self.substep, self.flags] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.virtual_ns.to_le_bytes());
        out.extend_from_slice(&self.bits.to_le_bytes());
        for v in self.robot {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.box_count.to_le_bytes());
        out.extend_from_slice(&self.sensor_count.to_le_bytes());
        for v in self.boxes.iter().flatten() {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in self.ranges {
            out.extend_from_slice(&v.to_le_bytes());
        }
        debug_assert_eq!(out.len(), WIRE_SIZE);
        out
    }

    /// Decodes [`RawFrame::to_bytes`]. Fails (never panics) on a wrong length, magic or
    /// version, or counts above [`MAX_BOXES`] / [`MAX_RANGES`].
    pub fn from_bytes(b: &[u8]) -> Result<Self, FrameError> {
        if b.len() != WIRE_SIZE {
            return Err(FrameError::Decode(format!(
                "expected {WIRE_SIZE} bytes, got {}",
                b.len()
            )));
        }
        let mut r = Reader { b, pos: 0 };
        let magic: [u8; 4] = r.take()?;
        if magic != WIRE_MAGIC {
            return Err(FrameError::Decode(format!(
                "bad magic {magic:02x?}, expected {WIRE_MAGIC:02x?} (\"LIDF\")"
            )));
        }
        let version = r.u32()?;
        if version != WIRE_VERSION {
            return Err(FrameError::Decode(format!(
                "unsupported layout version {version}, expected {WIRE_VERSION}"
            )));
        }
        let mut f = Self::zeroed();
        f.trial = r.u32()?;
        f.step = r.u32()?;
        f.substep = r.u32()?;
        f.flags = r.u32()?;
        f.virtual_ns = r.u64()?;
        f.bits = r.u64()?;
        for v in &mut f.robot {
            *v = r.f64()?;
        }
        f.box_count = r.u32()?;
        f.sensor_count = r.u32()?;
        for v in f.boxes.iter_mut().flatten() {
            *v = r.f64()?;
        }
        for v in &mut f.ranges {
            *v = r.f64()?;
        }
        if f.box_count as usize > MAX_BOXES {
            return Err(FrameError::Decode(format!(
                "box_count {} exceeds {MAX_BOXES}",
                f.box_count
            )));
        }
        if f.sensor_count as usize > MAX_RANGES {
            return Err(FrameError::Decode(format!(
                "sensor_count {} exceeds {MAX_RANGES}",
                f.sensor_count
            )));
        }
        Ok(f)
    }
}

/// A bounds-checked little-endian reader over a byte slice.
struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], FrameError> {
        let end = self.pos + N;
        let bytes = self
            .b
            .get(self.pos..end)
            .and_then(|s| <[u8; N]>::try_from(s).ok())
            .ok_or_else(|| FrameError::Decode(format!("input ends before byte {end}")))?;
        self.pos = end;
        Ok(bytes)
    }
    fn u32(&mut self) -> Result<u32, FrameError> {
        self.take().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Result<u64, FrameError> {
        self.take().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Result<f64, FrameError> {
        self.take().map(f64::from_le_bytes)
    }
}
