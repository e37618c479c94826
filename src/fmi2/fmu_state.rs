//! FMU states (`fmi2GetFMUstate` and friends): what a saved state holds ([`FmuState`]), its
//! serialized form, and the states an instance has handed out ([`FmuStates`]).
//!
//! Serialized form: a [`codec`] record of kind `"KEDFMU"`, format version
//! [`STATE_FORMAT_VERSION`], followed by a checksum:
//!
//! ```text
//!  "KEDFMU"          6 bytes   codec kind
//!  format version    u16 LE    = STATE_FORMAT_VERSION (2; version 1 was a hand-written layout)
//!  GUID              postcard  string
//!  model identifier  postcard  string
//!  instance state    postcard  u8, the ModelState discriminant
//!  time              postcard  f64 [s]
//!  start time        postcard  f64 [s]
//!  stop time         postcard  Option<f64> [s]
//!  tolerance         postcard  Option<f64>
//!  slave bytes       postcard  byte sequence (varint length + bytes): Slave::snapshot
//!  checksum          u64 LE    FNV-1a 64 of every byte before it
//! ```
//!
//! The slave bytes are the last field, so they end 8 bytes before the end of the blob.
//! Decoding checks the kind first (so foreign bytes are named as such), then the checksum,
//! and only then reads the fields; when the checksum does not match, the message says whether
//! the bytes look cut short ("truncated") or changed ("the checksum does not match"). It never
//! panics and never reads past the end.
//!
//! Handles: an `fmi2FMUstate` is the address of a boxed [`FmuState`] owned by the instance's
//! [`FmuStates`]. A pointer the importer hands back is looked up by address, never
//! dereferenced, so a pointer the instance did not hand out (freed, from another instance or
//! FMU, garbage) is refused exactly. The states the importer did not free are dropped with the
//! instance in `fmi2FreeInstance`.

use serde::{Deserialize, Serialize};

use super::state_machine::ModelState;
use super::types::fmi2FMUstate;
use crate::codec::{self, CodecError};

/// Codec kind of a serialized FMU state.
pub const STATE_KIND: &codec::Kind = b"KEDFMU";
/// Version of the serialized FMU-state format written and read by this FMU.
pub const STATE_FORMAT_VERSION: u16 = 2;
/// Length of the trailing checksum \[bytes\].
pub const CHECKSUM_LENGTH: usize = 8;

/// Why serialized FMU-state bytes were rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateDecodeError {
    #[error("the serialized FMU state is truncated: it has only {length} bytes.")]
    Truncated { length: usize },
    #[error(
        "the bytes are not a serialized FMU state of this FMU (they do not start with \"KEDFMU\")."
    )]
    NotAnFmuState,
    #[error(
        "the serialized FMU state has format version {found}; this FMU reads version {supported}."
    )]
    UnsupportedVersion { found: u16, supported: u16 },
    #[error("the serialized FMU state is corrupted: {reason}.")]
    Corrupted { reason: String },
}

impl StateDecodeError {
    fn from_codec(error: CodecError, length: usize) -> StateDecodeError {
        match error {
            CodecError::WrongKind { .. } => StateDecodeError::NotAnFmuState,
            CodecError::UnsupportedVersion {
                found, supported, ..
            } => StateDecodeError::UnsupportedVersion { found, supported },
            CodecError::Truncated { .. } => StateDecodeError::Truncated { length },
            CodecError::Malformed { reason, .. } => StateDecodeError::Corrupted { reason },
            CodecError::TrailingBytes { count, .. } => StateDecodeError::Corrupted {
                reason: format!("{count} bytes follow its fields"),
            },
        }
    }
}

/// A saved FMU state: the instance-layer state and the slave's `Slave::snapshot`.
#[derive(Debug, Clone, PartialEq)]
pub struct FmuState {
    pub(super) guid: String,
    pub(super) model_identifier: String,
    pub(super) state: ModelState,
    /// \[s\]
    pub(super) time: f64,
    /// \[s\]
    pub(super) start_time: f64,
    /// \[s\]
    pub(super) stop_time: Option<f64>,
    pub(super) tolerance: Option<f64>,
    pub(super) slave: Vec<u8>,
}

/// The record written (borrowing the state).
#[derive(Serialize)]
struct RecordRef<'a> {
    guid: &'a str,
    model_identifier: &'a str,
    state: u8,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    tolerance: Option<f64>,
    slave: &'a [u8],
}

/// The record read.
#[derive(Deserialize)]
struct Record {
    guid: String,
    model_identifier: String,
    state: u8,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    tolerance: Option<f64>,
    slave: Vec<u8>,
}

impl FmuState {
    pub fn guid(&self) -> &str {
        &self.guid
    }

    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }

    pub fn state(&self) -> ModelState {
        self.state
    }

    /// \[s\]
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn slave_bytes(&self) -> &[u8] {
        &self.slave
    }

    /// The serialized form (see the module documentation).
    pub fn encode(&self) -> Vec<u8> {
        self.encode_with_version(STATE_FORMAT_VERSION)
    }

    fn encode_with_version(&self, version: u16) -> Vec<u8> {
        let record = RecordRef {
            guid: &self.guid,
            model_identifier: &self.model_identifier,
            state: self.state as u8,
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
            tolerance: self.tolerance,
            slave: &self.slave,
        };
        let mut out = codec::encode(STATE_KIND, version, &record);
        let checksum = codec::fnv1a64(&out);
        out.extend_from_slice(&checksum.to_le_bytes());
        out
    }

    /// Reads the serialized form. Rejects, never panics on, and never reads past the end of,
    /// truncated, foreign, wrong-version or corrupted bytes.
    pub fn decode(bytes: &[u8]) -> Result<FmuState, StateDecodeError> {
        let length = bytes.len();
        let head = STATE_KIND.len().min(length);
        if bytes[..head] != STATE_KIND[..head] {
            return Err(StateDecodeError::NotAnFmuState);
        }
        if length < codec::HEADER_LENGTH + CHECKSUM_LENGTH {
            return Err(StateDecodeError::Truncated { length });
        }
        let (body, checksum) = bytes.split_at(length - CHECKSUM_LENGTH);
        let checksum = u64::from_le_bytes(checksum.try_into().unwrap_or_default());
        let decoded = codec::decode::<Record>(STATE_KIND, STATE_FORMAT_VERSION, body);
        if checksum != codec::fnv1a64(body) {
            // The fields are not trusted; reading them only tells a blob cut short from one
            // that was changed.
            return Err(match decoded {
                Err(CodecError::Truncated { .. }) => StateDecodeError::Truncated { length },
                _ => StateDecodeError::Corrupted {
                    reason: "the checksum does not match".to_owned(),
                },
            });
        }
        let record = decoded.map_err(|error| StateDecodeError::from_codec(error, length))?;
        let state = ModelState::from_saved_code(record.state).ok_or_else(|| {
            StateDecodeError::Corrupted {
                reason: format!(
                    "{} is not the code of a state an FMU state can hold",
                    record.state
                ),
            }
        })?;
        Ok(FmuState {
            guid: record.guid,
            model_identifier: record.model_identifier,
            state,
            time: record.time,
            start_time: record.start_time,
            stop_time: record.stop_time,
            tolerance: record.tolerance,
            slave: record.slave,
        })
    }
}

/// The FMU states an instance has handed out and the importer has not freed, each boxed so
/// that its address, the `fmi2FMUstate` the importer holds, stays put.
#[derive(Debug, Default)]
pub struct FmuStates {
    // Boxed: the handles are the boxes' addresses, which must not move when the vector grows.
    #[allow(clippy::vec_box)]
    states: Vec<Box<FmuState>>,
}

/// The address of a handle (the only thing ever done with a pointer the importer passes).
fn address(handle: fmi2FMUstate) -> usize {
    handle.addr()
}

impl FmuStates {
    /// Keeps `state` and returns its handle.
    pub fn insert(&mut self, state: FmuState) -> fmi2FMUstate {
        let mut boxed = Box::new(state);
        let handle = std::ptr::from_mut::<FmuState>(&mut boxed).cast();
        self.states.push(boxed);
        handle
    }

    fn position(&self, handle: fmi2FMUstate) -> Option<usize> {
        self.states
            .iter()
            .position(|state| std::ptr::from_ref::<FmuState>(state).addr() == address(handle))
    }

    /// The state behind a handle this instance handed out, `None` for any other pointer.
    pub fn get(&self, handle: fmi2FMUstate) -> Option<&FmuState> {
        self.position(handle).map(|i| &*self.states[i])
    }

    pub fn get_mut(&mut self, handle: fmi2FMUstate) -> Option<&mut FmuState> {
        self.position(handle).map(|i| &mut *self.states[i])
    }

    /// Forgets (and drops) the state behind `handle`; `None` when it is not one of ours.
    pub fn remove(&mut self, handle: fmi2FMUstate) -> Option<FmuState> {
        self.position(handle).map(|i| *self.states.swap_remove(i))
    }

    /// Number of states held.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> FmuState {
        FmuState {
            guid: "{guid}".into(),
            model_identifier: "Toy".into(),
            state: ModelState::StepComplete,
            time: 0.1 + 0.2,
            start_time: -0.0,
            stop_time: Some(10.0),
            tolerance: None,
            slave: (0..=255).collect(),
        }
    }

    #[test]
    fn layout_kind_version_slave_bytes_last_then_checksum() {
        let state = sample();
        let bytes = state.encode();
        assert_eq!(&bytes[..6], b"KEDFMU");
        assert_eq!(bytes[6..8], STATE_FORMAT_VERSION.to_le_bytes());
        let end = bytes.len() - CHECKSUM_LENGTH;
        assert_eq!(&bytes[end - 256..end], state.slave_bytes());
        assert_eq!(bytes[end..], codec::fnv1a64(&bytes[..end]).to_le_bytes());
        let back = FmuState::decode(&bytes).unwrap();
        assert_eq!(back, state);
        assert_eq!(back.time.to_bits(), state.time.to_bits());
        assert_eq!(back.start_time.to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn errors_name_what_is_wrong() {
        let bytes = sample().encode();
        for length in 0..bytes.len() {
            assert_eq!(
                FmuState::decode(&bytes[..length]),
                Err(StateDecodeError::Truncated { length }),
                "{length}"
            );
        }
        assert_eq!(
            FmuState::decode(b"PK\x03\x04 zip"),
            Err(StateDecodeError::NotAnFmuState)
        );
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            FmuState::decode(&longer),
            Err(StateDecodeError::Corrupted { .. })
        ));
        let mut changed = bytes.clone();
        changed[20] ^= 0x01;
        assert_eq!(
            FmuState::decode(&changed).unwrap_err().to_string(),
            "the serialized FMU state is corrupted: the checksum does not match."
        );
        assert_eq!(
            FmuState::decode(&sample().encode_with_version(1)),
            Err(StateDecodeError::UnsupportedVersion {
                found: 1,
                supported: 2
            })
        );
        // A state code no FMU state can hold, with a valid checksum.
        let mut state = sample();
        state.state = ModelState::Fatal;
        assert!(matches!(
            FmuState::decode(&state.encode()),
            Err(StateDecodeError::Corrupted { reason }) if reason.contains("9 is not the code")
        ));
    }

    #[test]
    fn handles_are_looked_up_never_dereferenced() {
        let mut states = FmuStates::default();
        let a = states.insert(sample());
        let b = states.insert(sample());
        assert_ne!(a, b);
        assert_eq!(states.len(), 2);
        states.get_mut(b).unwrap().time = 7.0;
        assert_eq!(states.get(b).unwrap().time, 7.0);
        assert_eq!(states.get(a).unwrap().time, sample().time);
        let mut local = sample();
        let stranger: fmi2FMUstate = std::ptr::from_mut(&mut local).cast();
        assert!(states.get(stranger).is_none());
        assert!(states.get(std::ptr::null_mut()).is_none());
        assert!(states.remove(a).is_some());
        assert!(states.get(a).is_none());
        assert!(states.remove(a).is_none());
        assert_eq!(states.get(b).unwrap().time, 7.0);
    }
}
