//! Serialized FMU states: a versioned, length- and checksum-checked blob.
//!
//! Layout: the glue's magic (8 bytes, [`MAGIC`] for FMI 2.0, [`MAGIC3`] for FMI 3.0) | format version (u32 LE) | the model's state version (u32 LE,
//! [`Model::STATE_VERSION`]) | GUID length (u32 LE) | GUID | payload length (u64 LE) | payload
//! (postcard of [`Core`]) | FNV-1a 64 of everything before (u64 LE).
//! The GUID ties a blob to the FMU (and interface) that wrote it; the state version to the
//! layout of the model's state, which can change while the interface (and so the GUID) stays.

use crate::{Core, Model};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// The magic of an FMI 2.0 FMU's states: a blob of the other version is refused by it.
pub const MAGIC: &[u8; 8] = b"FMI2RSST";
/// The magic of an FMI 3.0 FMU's states.
pub const MAGIC3: &[u8; 8] = b"FMI3RSST";
/// The layout of the blob around the payload.
pub const FORMAT_VERSION: u32 = 2;

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The blob of `core`, tagged with `magic` and the instance's GUID (instantiation token).
pub fn encode<M: Model, P: Serialize>(
    core: &Core<M, P>,
    magic: &[u8; 8],
    guid: &str,
) -> Result<Vec<u8>, String> {
    let payload = postcard::to_stdvec(core).map_err(|e| format!("cannot serialize the FMU state: {e}"))?;
    let mut out = Vec::with_capacity(payload.len() + guid.len() + 32);
    out.extend_from_slice(magic);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&M::STATE_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    Ok(out)
}

/// Split `n` bytes off the front of `rest`, or say what was truncated.
fn take<'a>(rest: &mut &'a [u8], n: usize, what: &str) -> Result<&'a [u8], String> {
    if rest.len() < n {
        return Err(format!("serialized FMU state truncated in the {what}"));
    }
    let (head, tail) = rest.split_at(n);
    *rest = tail;
    Ok(head)
}

/// The state in `bytes`, if it is a whole blob of this magic and GUID whose model passes
/// [`Model::validate`].
pub fn decode<M: Model, P: DeserializeOwned>(
    bytes: &[u8],
    magic: &[u8; 8],
    guid: &str,
) -> Result<Core<M, P>, String> {
    let mut rest = bytes;
    if take(&mut rest, 8, "header")? != magic {
        return Err("not a serialized FMU state of this exporter (bad magic)".into());
    }
    let version = u32::from_le_bytes(take(&mut rest, 4, "header")?.try_into().unwrap_or_default());
    if version != FORMAT_VERSION {
        return Err(format!("serialized FMU state has format version {version}, expected {FORMAT_VERSION}"));
    }
    let state = u32::from_le_bytes(take(&mut rest, 4, "header")?.try_into().unwrap_or_default());
    let glen = u32::from_le_bytes(take(&mut rest, 4, "header")?.try_into().unwrap_or_default()) as usize;
    let g = take(&mut rest, glen, "GUID")?;
    if g != guid.as_bytes() {
        return Err(format!(
            "serialized FMU state belongs to GUID {}, not {guid}",
            String::from_utf8_lossy(g)
        ));
    }
    // Same FMU, but is it the same layout of its state?
    if state != M::STATE_VERSION {
        return Err(format!(
            "serialized FMU state was written by a build of this FMU with state version {state}; this binary reads version {}",
            M::STATE_VERSION
        ));
    }
    let plen = u64::from_le_bytes(take(&mut rest, 8, "header")?.try_into().unwrap_or_default());
    let plen = usize::try_from(plen).map_err(|_| "serialized FMU state: length overflows".to_string())?;
    let payload = take(&mut rest, plen, "payload")?;
    let sum = take(&mut rest, 8, "checksum")?;
    if !rest.is_empty() {
        return Err(format!("serialized FMU state has {} trailing bytes", rest.len()));
    }
    let body = &bytes[..bytes.len() - 8];
    if fnv1a(body).to_le_bytes() != sum {
        return Err("serialized FMU state is corrupt (checksum mismatch)".into());
    }
    let core: Core<M, P> =
        postcard::from_bytes(payload).map_err(|e| format!("serialized FMU state does not decode: {e}"))?;
    if !core.times_ok() {
        return Err("serialized FMU state refused: its time, start time or stop time is not finite".into());
    }
    core.model.validate().map_err(|e| format!("serialized FMU state refused: {e}"))?;
    Ok(core)
}
