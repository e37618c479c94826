//! One versioned byte format for every saved state: simulation snapshots, the FMU slave's
//! snapshot and the serialized FMU state.
//!
//! A record is
//!
//! ```text
//!  kind      6 bytes   ASCII name of what the record holds (e.g. "KEDFMU", "KEDSIM")
//!  version   u16 LE    format version of that kind
//!  payload   postcard  the kind's serde struct (f64 as its 8 IEEE-754 bytes, bit-exact;
//!                      integers and lengths as varints)
//! ```
//!
//! Decoding never panics and never reads past the end: foreign bytes, another kind, another
//! version, a truncated or malformed payload and trailing bytes are each an error that says
//! so. Checking the decoded numbers (finite, consistent with the model) is the owner's job.
//!
//! This module depends on nothing else in the crate, so the generic FMI layer may use it.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// The kind name of a record (6 ASCII bytes).
pub type Kind = [u8; 6];

/// Why bytes were not a record of the expected kind.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodecError {
    #[error("the bytes are not a {expected} record (they do not start with \"{expected}\")")]
    WrongKind { expected: String },
    #[error("the {kind} record has format version {found}; this build reads version {supported}")]
    UnsupportedVersion {
        kind: String,
        found: u16,
        supported: u16,
    },
    #[error("the {kind} record is truncated ({length} bytes)")]
    Truncated { kind: String, length: usize },
    #[error("the {kind} record is malformed: {reason}")]
    Malformed { kind: String, reason: String },
    #[error("{count} bytes follow the {kind} record")]
    TrailingBytes { kind: String, count: usize },
}

fn kind_name(kind: &Kind) -> String {
    String::from_utf8_lossy(kind).into_owned()
}

/// Length of the record header (kind and version) \[bytes\].
pub const HEADER_LENGTH: usize = 8;

/// The record of `value` as `kind`, format `version`.
pub fn encode<T: Serialize>(kind: &Kind, version: u16, value: &T) -> Vec<u8> {
    let mut out = Vec::with_capacity(256);
    out.extend_from_slice(kind);
    out.extend_from_slice(&version.to_le_bytes());
    // Plain data (numbers, strings, vectors, options) always serializes.
    postcard::to_io(value, &mut out).expect("plain data serializes");
    out
}

/// The value of a record of `kind`, format `version`, that fills `bytes` exactly.
pub fn decode<T: DeserializeOwned>(
    kind: &Kind,
    version: u16,
    bytes: &[u8],
) -> Result<T, CodecError> {
    let name = || kind_name(kind);
    let head = kind.len().min(bytes.len());
    if bytes[..head] != kind[..head] {
        return Err(CodecError::WrongKind { expected: name() });
    }
    if bytes.len() < HEADER_LENGTH {
        return Err(CodecError::Truncated {
            kind: name(),
            length: bytes.len(),
        });
    }
    let found = u16::from_le_bytes([bytes[6], bytes[7]]);
    if found != version {
        return Err(CodecError::UnsupportedVersion {
            kind: name(),
            found,
            supported: version,
        });
    }
    let (value, rest) =
        postcard::take_from_bytes::<T>(&bytes[HEADER_LENGTH..]).map_err(|e| match e {
            postcard::Error::DeserializeUnexpectedEnd => CodecError::Truncated {
                kind: name(),
                length: bytes.len(),
            },
            other => CodecError::Malformed {
                kind: name(),
                reason: other.to_string(),
            },
        })?;
    if !rest.is_empty() {
        return Err(CodecError::TrailingBytes {
            kind: name(),
            count: rest.len(),
        });
    }
    Ok(value)
}

/// 64-bit FNV-1a hash (the checksum of the serialized FMU state).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Sample {
        time: f64,
        name: String,
        flag: Option<f64>,
        values: Vec<f64>,
        inner: Vec<u8>,
    }

    fn sample() -> Sample {
        Sample {
            time: 0.1 + 0.2,
            name: "rocker".into(),
            flag: Some(-0.0),
            values: vec![f64::MIN_POSITIVE, 1e308, -3.5, f64::NAN],
            inner: vec![1, 2, 3],
        }
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let bytes = encode(b"KEDTST", 3, &sample());
        assert_eq!(&bytes[..6], b"KEDTST");
        assert_eq!(u16::from_le_bytes([bytes[6], bytes[7]]), 3);
        let back: Sample = decode(b"KEDTST", 3, &bytes).unwrap();
        assert_eq!(back.time.to_bits(), sample().time.to_bits());
        assert_eq!(back.flag.unwrap().to_bits(), (-0.0f64).to_bits());
        for (a, b) in back.values.iter().zip(&sample().values) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(back.name, "rocker");
        assert_eq!(back.inner, [1, 2, 3]);
    }

    #[test]
    fn foreign_versions_truncations_and_trailing_bytes_are_refused() {
        let bytes = encode(b"KEDTST", 3, &sample());
        let error = decode::<Sample>(b"KEDOTH", 3, &bytes).unwrap_err();
        assert_eq!(
            error.to_string(),
            "the bytes are not a KEDOTH record (they do not start with \"KEDOTH\")"
        );
        assert!(matches!(
            decode::<Sample>(b"KEDTST", 4, &bytes),
            Err(CodecError::UnsupportedVersion {
                found: 3,
                supported: 4,
                ..
            })
        ));
        for length in 0..bytes.len() {
            let result = decode::<Sample>(b"KEDTST", 3, &bytes[..length]);
            assert!(result.is_err(), "length {length}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            decode::<Sample>(b"KEDTST", 3, &longer),
            Err(CodecError::TrailingBytes { count: 1, .. })
        ));
    }

    #[test]
    fn every_damaged_byte_is_an_error_or_a_value_never_a_panic() {
        let bytes = encode(b"KEDTST", 3, &sample());
        for position in 0..bytes.len() {
            for mask in [0x01u8, 0x80, 0xff] {
                let mut damaged = bytes.clone();
                damaged[position] ^= mask;
                let _ = decode::<Sample>(b"KEDTST", 3, &damaged);
            }
        }
        // A length prefix claiming far more than the bytes hold is refused without allocating it.
        let mut huge = bytes[..HEADER_LENGTH + 8].to_vec();
        huge.extend_from_slice(&[0x06, b'r', b'o', b'c', b'k', b'e', b'r', 0]);
        huge.extend_from_slice(&[0xff, 0xff, 0xff, 0xff, 0x0f]);
        assert!(decode::<Sample>(b"KEDTST", 3, &huge).is_err());
    }

    #[test]
    fn fnv1a64_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
