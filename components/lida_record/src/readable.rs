//! What of a recording can be read: whether it is MCAP at all, and, for one the recorder did
//! not finish (a crash, a full disk, a copy cut short), how far its records are whole. After a
//! crash the readable part is what there is: `lida inspect` and `lida replay --verify` use it
//! and say where it ends, rather than refusing the file.

use mcap::records::Record;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The bytes every MCAP file starts with.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Where an unfinished recording's whole records end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Cut {
    /// Bytes of whole records (from the start).
    pub readable_bytes: u64,
    /// The file's size.
    pub file_bytes: u64,
    /// Whole chunks in the readable part.
    pub chunks: u64,
}

impl std::fmt::Display for Cut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "its whole records end at byte {} of {}, after {} complete chunk(s)",
            self.readable_bytes, self.file_bytes, self.chunks
        )
    }
}

/// Reads `path`, which must be an MCAP file: an error names a file that is not one.
pub fn read(path: &Path) -> Result<Vec<u8>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if !bytes.starts_with(MAGIC) {
        return Err(format!(
            "{} is not an MCAP recording (it does not begin with MCAP's magic bytes)",
            path.display()
        ));
    }
    Ok(bytes)
}

/// How far the records of `bytes` (an MCAP file) are whole: each record is an opcode, a
/// little-endian u64 length and that many bytes. `None` for a file that ends with its footer
/// and closing magic, which is finished.
pub fn cut(bytes: &[u8]) -> Option<Cut> {
    if bytes.len() >= 2 * MAGIC.len() && bytes.ends_with(MAGIC) {
        return None;
    }
    let (mut at, mut chunks) = (MAGIC.len(), 0);
    while let Some(head) = bytes.get(at..at + 9) {
        let length = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
        let end = (at as u64 + 9).saturating_add(length);
        if end > bytes.len() as u64 {
            break;
        }
        chunks += u64::from(head[0] == mcap::records::op::CHUNK);
        at = end as usize;
    }
    Some(Cut {
        readable_bytes: at as u64,
        file_bytes: bytes.len() as u64,
        chunks,
    })
}

/// The metadata records of the whole records of `bytes` (for a file without a summary).
pub fn metadata(bytes: &[u8], cut: &Cut) -> BTreeMap<String, BTreeMap<String, String>> {
    let whole = &bytes[..cut.readable_bytes as usize];
    let Ok(reader) = mcap::read::LinearReader::new_with_options(
        whole,
        mcap::read::Options::IgnoreEndMagic.into(),
    ) else {
        return BTreeMap::new();
    };
    reader
        .map_while(Result::ok)
        .filter_map(|r| match r {
            Record::Metadata(m) => Some((m.name, m.metadata)),
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_walked_to_the_last_whole_one() {
        let mut bytes = MAGIC.to_vec();
        for (op, body) in [(1u8, vec![0u8; 4]), (mcap::records::op::CHUNK, vec![7; 10])] {
            bytes.push(op);
            bytes.extend((body.len() as u64).to_le_bytes());
            bytes.extend(body);
        }
        let whole = bytes.len() as u64;
        bytes.extend([mcap::records::op::CHUNK, 100, 0, 0, 0, 0, 0, 0, 0, 1, 2]);
        let cut = cut(&bytes).expect("unfinished");
        assert_eq!((cut.readable_bytes, cut.chunks), (whole, 1));
        assert_eq!(cut.file_bytes, bytes.len() as u64);
        let mut finished = bytes[..whole as usize].to_vec();
        finished.extend(MAGIC);
        assert_eq!(super::cut(&finished), None);
    }
}
