//! Tests across crates: see tests/tests and tests/python.
