//! CDR (de)serialisation of whole ROS 2 messages, including the 4-byte encapsulation header.
//!
//! A serialised ROS 2 message (on the wire, in rosbag2 and in MCAP with message encoding `cdr`)
//! starts with a 4-byte RTPS encapsulation header: `00 01 00 00` for little-endian plain CDR,
//! `00 00 00 00` for big-endian. The last two bytes are options and are ignored on read. CDR
//! alignment is measured from the byte after that header, which is why the payload is handed to
//! `cdr_encoding` without it.
//!
//! [`decode`] never panics on arbitrary input (tested with proptest in `tests/bag_storage.rs`):
//! a short buffer, an unknown header or a payload that does not match the type is a [`CdrError`]
//! naming the byte length and the Rust type.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// Encapsulation header written by [`encode`]: CDR, little-endian, no options.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Encapsulation header of big-endian CDR.
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Why a message could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error("CDR message of {len} bytes is shorter than the 4-byte encapsulation header (decoding {type_name})")]
    TooShort { len: usize, type_name: &'static str },
    #[error(
        "unsupported CDR encapsulation {header:02x?} in a message of {len} bytes (decoding {type_name}): \
         only plain CDR, 00 01 (little-endian) or 00 00 (big-endian), is supported"
    )]
    UnknownHeader { header: [u8; 2], len: usize, type_name: &'static str },
    #[error("CDR payload of {len} bytes (after the header) does not decode as {type_name}: {source}")]
    Payload {
        len: usize,
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
    #[error("cannot CDR-encode {type_name}: {source}")]
    Encode {
        type_name: &'static str,
        #[source]
        source: cdr_encoding::Error,
    },
}

/// Serialises `value` as a complete ROS 2 message: header `00 01 00 00`, then little-endian CDR.
///
/// Fails only when the value's `Serialize` cannot be expressed in CDR (e.g. a map or a sequence
/// of unknown length), which is a programming error in the message type.
pub fn try_encode<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(value)
        .map_err(|source| CdrError::Encode { type_name: std::any::type_name::<T>(), source })?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Like [`try_encode`] for the ROS message structs, whose serialisation cannot fail (structs of
/// primitives, strings, fixed arrays and sequences).
///
/// # Panics
/// If `T`'s serialisation is not representable in CDR, see [`try_encode`].
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    match try_encode(value) {
        Ok(bytes) => bytes,
        Err(e) => panic!("{e}"),
    }
}

/// Decodes a complete ROS 2 message (header + CDR payload) into `T`.
///
/// Trailing bytes after the value are accepted (CDR writers pad to a multiple of 4).
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    let type_name = std::any::type_name::<T>();
    if bytes.len() < 4 {
        return Err(CdrError::TooShort { len: bytes.len(), type_name });
    }
    let payload = &bytes[4..];
    let result = match [bytes[0], bytes[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(payload),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(payload),
        header => return Err(CdrError::UnknownHeader { header, len: bytes.len(), type_name }),
    };
    result.map(|(value, _consumed)| value).map_err(|source| CdrError::Payload { len: payload.len(), type_name, source })
}
