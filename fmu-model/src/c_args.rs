//! The C arguments both glues read: arrays and strings from an importer, checked for NULL, and
//! the text of a caught panic. The only `unsafe` of this crate; what makes each call sound is
//! the FMI contract the glue's caller promises (an array holds the count the call says, a
//! non-null string is NUL-terminated).
#![allow(unsafe_code, clippy::missing_safety_doc)]

use std::ffi::CStr;
use std::os::raw::c_char;

/// The message of a caught panic.
pub fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

#[cold]
#[inline(never)]
fn null_array(what: &str, n: usize) -> String {
    format!("{what} is NULL but {n} values were requested")
}

/// A slice from a C array of `n` elements, refusing NULL unless the array is empty.
///
/// # Safety
/// A non-null `p` points to `n` initialized elements that live as long as the slice is used.
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(null_array(what, n));
    }
    // SAFETY: non-null, and n elements by the caller's contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// As [`slice()`], for an array the call writes.
///
/// # Safety
/// As [`slice()`], and nothing else refers to the array while the slice is used.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(null_array(what, n));
    }
    // SAFETY: as in slice.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The text of a C string, refusing NULL; invalid UTF-8 is replaced.
///
/// # Safety
/// A non-null `p` is a NUL-terminated string.
pub unsafe fn text(p: *const c_char, what: &str) -> Result<String, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: a non-null string is NUL-terminated (the caller's contract).
    Ok(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}
