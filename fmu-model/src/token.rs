//! The instantiation token (FMI 2.0's GUID): a hash of the whole description, so that any
//! change of the interface, a default or a capability gives a new one. Each version hashes its
//! own `modelDescription.xml`, rendered with the token left empty.

use sha2::{Digest, Sha256};

/// Length of a token's text, `{8-4-4-4-12}` hex digits.
pub const TOKEN_LEN: usize = 38;

/// The token of a description rendered with an empty token: the first 16 bytes of its SHA-256,
/// as a GUID.
pub fn of(xml_without_token: &str) -> String {
    let h = Sha256::digest(xml_without_token.as_bytes());
    let hex: String = h.iter().take(16).map(|b| format!("{b:02x}")).collect();
    format!("{{{}-{}-{}-{}-{}}}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

/// A binary's own token, computed at its first instantiation and read by every instance after
/// (rendering and hashing the XML cost about 2 M instructions, 1 % of a 20 s closed-loop run).
/// A constant of the binary, not state; kept inline, without heap, so that unloading the
/// library leaves nothing allocated behind. Typed by its model, so that one cell cannot serve
/// two; a binary holds one cell per FMI version.
pub struct OwnToken<M>(std::sync::OnceLock<[u8; TOKEN_LEN]>, std::marker::PhantomData<fn() -> M>);

impl<M> OwnToken<M> {
    /// An empty cell.
    pub const fn new() -> OwnToken<M> {
        OwnToken(std::sync::OnceLock::new(), std::marker::PhantomData)
    }

    /// The token `compute` gives, computed once.
    pub fn get(&self, compute: impl FnOnce() -> Result<String, String>) -> Result<String, String> {
        if let Some(b) = self.0.get() {
            return Ok(String::from_utf8_lossy(b).into_owned());
        }
        let g = compute()?;
        let bytes =
            g.as_bytes().try_into().map_err(|_| format!("token {g} is not {TOKEN_LEN} characters"))?;
        // Another thread may have set it first: the same value.
        let _ = self.0.set(bytes);
        Ok(g)
    }
}

impl<M> Default for OwnToken<M> {
    fn default() -> OwnToken<M> {
        OwnToken::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_token_is_a_guid_of_the_text_and_computed_once() {
        let t = of("<x/>");
        assert_eq!(t.len(), TOKEN_LEN);
        assert_eq!(t.matches('-').count(), 4);
        assert_ne!(t, of("<y/>"));
        let cell = OwnToken::<()>::new();
        assert_eq!(cell.get(|| Ok(t.clone())).unwrap(), t);
        // The second call does not compute.
        assert_eq!(cell.get(|| Err("computed twice".into())).unwrap(), t);
    }
}
