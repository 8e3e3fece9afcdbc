//! Saved FMU states (`fmi2GetFMUstate` & co) and their serialized form.
//!
//! The serialized form is an envelope, the one place that checks format
//! version, GUID, length and checksum, around a serde-derived payload
//! (integers of the envelope little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic [`STATE_MAGIC`] = `b"RPFMUST1"` |
//! | 4 | format version `u32` = [`STATE_FORMAT_VERSION`] (2) |
//! | 4 | GUID length `u32` (≤ [`MAX_GUID_LEN`]) |
//! | n | GUID bytes (UTF-8) |
//! | 8 | payload length `u64` (exactly the bytes up to the checksum) |
//! | m | payload: a postcard-encoded [`StatePayload`] |
//! | 8 | FNV-1a 64-bit checksum of all bytes before it |
//!
//! The payload ([`StatePayload`], in postcard's encoding: varint lengths,
//! f64 as 8 little-endian bytes): machine state `u8`, last doStep status
//! `u8`, the communication step size seen so far (`Option<f64>`), then the
//! model's `state_bytes()` (a byte string; the plate and the motor put
//! their own serde-derived, postcard-encoded state there). Decoding reads
//! nothing outside the announced payload, refuses trailing bytes, and
//! checks every value (known machine state and status, a finite positive
//! step size); the model checks its bytes in `restore_state`.
//!
//! Format version 1 (before serde) had a hand-written layer section of 11
//! bytes; its states are refused with the version in the message.

use super::instance::MachineState;
use super::types::fmi2Status;
use serde::{Deserialize, Serialize};

pub const STATE_MAGIC: &[u8; 8] = b"RPFMUST1";
pub const STATE_FORMAT_VERSION: u32 = 2;
/// Longest GUID accepted when deserializing.
pub const MAX_GUID_LEN: usize = 1024;
/// Tag at the start of every in-memory state, checked before use.
pub(crate) const STATE_BOX_TAG: u64 = 0x5250_5354_4154_4531; // "RPSTATE1"

/// The payload of a serialized state (serde-derived, postcard-encoded):
/// the layer's snapshot ([`LayerSnapshot`], enums as their numbers) and the
/// model's bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatePayload {
    pub machine: u8,
    pub last_step_status: u8,
    pub step_size: Option<f64>,
    pub model: Vec<u8>,
}

/// The same fields borrowed, to encode without copying the model's bytes
/// (postcard writes a `&[u8]` as it writes the `Vec<u8>` of
/// [`StatePayload`]).
#[derive(Serialize)]
struct StatePayloadRef<'a> {
    machine: u8,
    last_step_status: u8,
    step_size: Option<f64>,
    model: &'a [u8],
}

/// 64-bit FNV-1a hash.
pub fn fnv1a64(data: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in data {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// What the layer itself keeps in a state (time is the model's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerSnapshot {
    pub machine: MachineState,
    pub last_step_status: fmi2Status,
    pub step_size: Option<f64>,
}

impl LayerSnapshot {
    /// The snapshot of a decoded payload: a known machine state other than
    /// Fatal, a doStep status of OK, Warning, Discard or Error, a finite
    /// positive step size.
    fn from_payload(p: &StatePayload) -> Result<Self, String> {
        let machine = MachineState::from_u8(p.machine)
            .filter(|m| *m != MachineState::Fatal)
            .ok_or_else(|| format!("invalid instance state {} in FMU state", p.machine))?;
        let last_step_status = fmi2Status::from_c(p.last_step_status as i32)
            .filter(|s| {
                matches!(
                    s,
                    fmi2Status::fmi2OK | fmi2Status::fmi2Warning | fmi2Status::fmi2Discard | fmi2Status::fmi2Error
                )
            })
            .ok_or_else(|| format!("invalid last doStep status {} in FMU state", p.last_step_status))?;
        let step_size = match p.step_size {
            None => None,
            Some(h) if h.is_finite() && h > 0.0 => Some(h),
            Some(h) => return Err(format!("invalid communication step size {h} in FMU state")),
        };
        Ok(LayerSnapshot { machine, last_step_status, step_size })
    }
}

/// An in-memory FMU state; `Box::into_raw` of it is the `fmi2FMUstate`.
#[derive(Debug)]
pub struct FmuStateBox {
    pub(crate) tag: u64,
    pub guid: String,
    pub layer: LayerSnapshot,
    pub model: Vec<u8>,
}

impl FmuStateBox {
    pub fn new(guid: &str, layer: LayerSnapshot, model: Vec<u8>) -> Self {
        FmuStateBox { tag: STATE_BOX_TAG, guid: guid.to_string(), layer, model }
    }

    /// The postcard encoding of the payload (layer snapshot, model bytes).
    fn payload(&self) -> Vec<u8> {
        let l = &self.layer;
        postcard::to_stdvec(&StatePayloadRef {
            machine: l.machine as u8,
            last_step_status: l.last_step_status as u8,
            step_size: l.step_size,
            model: &self.model,
        })
        .expect("an FMU state payload encodes")
    }

    pub fn serialized_size(&self) -> usize {
        let payload = postcard::experimental::serialized_size(&StatePayloadRef {
            machine: self.layer.machine as u8,
            last_step_status: self.layer.last_step_status as u8,
            step_size: self.layer.step_size,
            model: &self.model,
        })
        .expect("an FMU state payload encodes");
        8 + 4 + 4 + self.guid.len() + 8 + payload + 8
    }

    pub fn serialize(&self) -> Vec<u8> {
        let payload = self.payload();
        let mut out = Vec::with_capacity(8 + 4 + 4 + self.guid.len() + 8 + payload.len() + 8);
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&STATE_FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(self.guid.len() as u32).to_le_bytes());
        out.extend_from_slice(self.guid.as_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        let sum = fnv1a64(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        debug_assert_eq!(out.len(), self.serialized_size());
        out
    }

    /// Parse serialized bytes; `expected_guid` must match the embedded GUID.
    /// Never reads outside `bytes`.
    pub fn deserialize(bytes: &[u8], expected_guid: &str) -> Result<FmuStateBox, String> {
        let mut r = Reader { b: bytes, pos: 0 };
        let magic = r.take(8, "magic")?;
        if magic != STATE_MAGIC {
            return Err("not a serialized FMU state of this FMU (wrong magic bytes)".into());
        }
        let version = r.u32("format version")?;
        if version != STATE_FORMAT_VERSION {
            return Err(format!(
                "serialized FMU state has format version {version}, this FMU reads version {STATE_FORMAT_VERSION}"
            ));
        }
        let guid_len = r.u32("GUID length")? as usize;
        if guid_len > MAX_GUID_LEN {
            return Err(format!("serialized FMU state: GUID length {guid_len} exceeds {MAX_GUID_LEN}"));
        }
        let guid = r.take(guid_len, "GUID")?;
        let guid =
            std::str::from_utf8(guid).map_err(|_| "serialized FMU state: GUID is not UTF-8".to_string())?.to_string();
        let payload_len = r.u64("payload length")?;
        let remaining = (bytes.len() - r.pos) as u64;
        if remaining < 8 || payload_len > remaining - 8 {
            return Err(format!(
                "serialized FMU state is truncated: payload of {payload_len} bytes + 8 checksum bytes announced, {remaining} bytes left"
            ));
        }
        if payload_len < remaining - 8 {
            return Err(format!(
                "serialized FMU state is too long: {} bytes after the checksum",
                remaining - 8 - payload_len
            ));
        }
        let payload = r.take(payload_len as usize, "payload")?;
        let body_end = r.pos;
        let sum = r.u64("checksum")?;
        if sum != fnv1a64(&bytes[..body_end]) {
            return Err("serialized FMU state is corrupted (checksum mismatch)".into());
        }
        if guid != expected_guid {
            return Err(format!(
                "serialized FMU state belongs to GUID '{guid}', this instance has GUID '{expected_guid}'"
            ));
        }
        let (p, rest) = postcard::take_from_bytes::<StatePayload>(payload)
            .map_err(|e| format!("serialized FMU state: the payload does not decode ({e})"))?;
        if !rest.is_empty() {
            return Err(format!("serialized FMU state: {} bytes after the payload's data", rest.len()));
        }
        let layer = LayerSnapshot::from_payload(&p)?;
        Ok(FmuStateBox::new(&guid, layer, p.model))
    }
}

struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if n > self.b.len() - self.pos {
            return Err(format!("serialized FMU state is truncated (in {what})"));
        }
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }
    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_known_values() {
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    fn sample() -> FmuStateBox {
        FmuStateBox::new(
            "{guid}",
            LayerSnapshot {
                machine: MachineState::StepComplete,
                last_step_status: fmi2Status::fmi2Discard,
                step_size: Some(0.5),
            },
            vec![1, 2, 3, 4, 5],
        )
    }

    #[test]
    fn roundtrip_and_refusals() {
        let s = sample();
        let b = s.serialize();
        assert_eq!(b.len(), s.serialized_size());
        let d = FmuStateBox::deserialize(&b, "{guid}").unwrap();
        assert_eq!((d.guid.as_str(), d.layer, d.model.as_slice()), ("{guid}", s.layer, s.model.as_slice()));
        // every truncation refused
        for n in 0..b.len() {
            assert!(FmuStateBox::deserialize(&b[..n], "{guid}").is_err(), "truncated to {n}");
        }
        // trailing byte refused
        let mut long = b.clone();
        long.push(0);
        assert!(FmuStateBox::deserialize(&long, "{guid}").is_err());
        // every single-bit flip refused
        for i in 0..b.len() {
            let mut c = b.clone();
            c[i] ^= 0x10;
            assert!(FmuStateBox::deserialize(&c, "{guid}").is_err(), "flip at {i}");
        }
        assert!(FmuStateBox::deserialize(&b, "{other}").unwrap_err().contains("GUID"));
    }
}
