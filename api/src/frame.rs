//! The binary snapshot frame sent over the job websocket.
//!
//! Layout (all integers and floats little-endian, no padding):
//!
//! | bytes            | content                                              |
//! |------------------|------------------------------------------------------|
//! | 4                | magic `GFFR`                                         |
//! | 2                | layout version, `u16` (currently 1)                  |
//! | 8                | simulated time, `f64`, s                             |
//! | 8                | step, `u64`                                          |
//! | 4                | particle count `n`, `u32`                            |
//! | 2                | field count `m`, `u16`                               |
//! | per field        | name length `u16`, then the name as UTF-8            |
//! | 8 n              | positions, `f32` x, y interleaved, m                 |
//! | n                | particle kinds, `u8` (0 material, 1 wall, 2 ghost)   |
//! | 4 n per field    | each field's values, `f32`, in the order of names    |

/// The magic bytes at the start of every frame.
pub const FRAME_MAGIC: [u8; 4] = *b"GFFR";
/// The layout version this crate writes and reads.
pub const FRAME_VERSION: u16 = 1;

/// A decoded frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameData {
    pub time_s: f64,
    pub step: u64,
    pub positions: Vec<[f32; 2]>,
    pub kinds: Vec<u8>,
    pub fields: Vec<(String, Vec<f32>)>,
}

/// A frame borrowed for encoding, so the producer need not copy its arrays.
#[derive(Debug, Clone, Copy)]
pub struct FrameView<'a> {
    pub time_s: f64,
    pub step: u64,
    pub positions: &'a [[f32; 2]],
    pub kinds: &'a [u8],
    pub fields: &'a [(String, Vec<f32>)],
}

impl FrameData {
    pub fn view(&self) -> FrameView<'_> {
        FrameView {
            time_s: self.time_s,
            step: self.step,
            positions: &self.positions,
            kinds: &self.kinds,
            fields: &self.fields,
        }
    }
}

/// Why a byte string is not a frame.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameError {
    BadMagic,
    UnsupportedVersion(u16),
    Truncated,
    BadFieldName,
    /// Kinds or a field do not have one entry per particle (when encoding).
    LengthMismatch,
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::BadMagic => f.write_str("not a grainflow frame (bad magic)"),
            FrameError::UnsupportedVersion(v) => write!(f, "unsupported frame version {v}"),
            FrameError::Truncated => f.write_str("frame is truncated"),
            FrameError::BadFieldName => f.write_str("field name is not UTF-8"),
            FrameError::LengthMismatch => f.write_str("array length differs from particle count"),
        }
    }
}

impl std::error::Error for FrameError {}

/// Encodes a frame in the layout above.
pub fn encode_frame(frame: FrameView<'_>) -> Result<Vec<u8>, FrameError> {
    let n = frame.positions.len();
    if frame.kinds.len() != n || frame.fields.iter().any(|(_, v)| v.len() != n) {
        return Err(FrameError::LengthMismatch);
    }
    let names: usize = frame.fields.iter().map(|(name, _)| 2 + name.len()).sum();
    let mut out = Vec::with_capacity(28 + names + n * (9 + 4 * frame.fields.len()));
    out.extend_from_slice(&FRAME_MAGIC);
    out.extend_from_slice(&FRAME_VERSION.to_le_bytes());
    out.extend_from_slice(&frame.time_s.to_le_bytes());
    out.extend_from_slice(&frame.step.to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&(frame.fields.len() as u16).to_le_bytes());
    for (name, _) in frame.fields {
        out.extend_from_slice(&(name.len() as u16).to_le_bytes());
        out.extend_from_slice(name.as_bytes());
    }
    for p in frame.positions {
        out.extend_from_slice(&p[0].to_le_bytes());
        out.extend_from_slice(&p[1].to_le_bytes());
    }
    out.extend_from_slice(frame.kinds);
    for (_, values) in frame.fields {
        for v in values {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(out)
}

struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], FrameError> {
        if self.bytes.len() < n {
            return Err(FrameError::Truncated);
        }
        let (head, tail) = self.bytes.split_at(n);
        self.bytes = tail;
        Ok(head)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], FrameError> {
        Ok(self.take(N)?.try_into().expect("length checked"))
    }
    fn f32s(&mut self, n: usize) -> Result<Vec<f32>, FrameError> {
        let raw = self.take(n.checked_mul(4).ok_or(FrameError::Truncated)?)?;
        Ok(raw.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("chunk of 4"))).collect())
    }
}

/// Decodes a frame written by [`encode_frame`].
pub fn decode_frame(bytes: &[u8]) -> Result<FrameData, FrameError> {
    let mut r = Reader { bytes };
    if r.array::<4>()? != FRAME_MAGIC {
        return Err(FrameError::BadMagic);
    }
    let version = u16::from_le_bytes(r.array()?);
    if version != FRAME_VERSION {
        return Err(FrameError::UnsupportedVersion(version));
    }
    let time_s = f64::from_le_bytes(r.array()?);
    let step = u64::from_le_bytes(r.array()?);
    let n = u32::from_le_bytes(r.array()?) as usize;
    let field_count = u16::from_le_bytes(r.array()?) as usize;
    let mut names = Vec::with_capacity(field_count);
    for _ in 0..field_count {
        let len = u16::from_le_bytes(r.array()?) as usize;
        let name = std::str::from_utf8(r.take(len)?).map_err(|_| FrameError::BadFieldName)?;
        names.push(name.to_string());
    }
    let xy = r.f32s(n.checked_mul(2).ok_or(FrameError::Truncated)?)?;
    let positions = xy.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    let kinds = r.take(n)?.to_vec();
    let mut fields = Vec::with_capacity(field_count);
    for name in names {
        fields.push((name, r.f32s(n)?));
    }
    Ok(FrameData { time_s, step, positions, kinds, fields })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let frame = FrameData {
            time_s: 0.125,
            step: 42,
            positions: vec![[0.0, 1.0], [2.5, -3.0]],
            kinds: vec![0, 1],
            fields: vec![("pressure".into(), vec![1.0, 2.0]), ("velocity_x".into(), vec![-1.0, 0.5])],
        };
        let bytes = encode_frame(frame.view()).unwrap();
        assert_eq!(&bytes[..4], b"GFFR");
        assert_eq!(decode_frame(&bytes).unwrap(), frame);
        assert_eq!(decode_frame(&bytes[..bytes.len() - 1]), Err(FrameError::Truncated));
    }
}
