//! Hostile archives: nothing is written outside the target folder, each gives a clear error.

mod common;

use common::{model_description, zip_with};
use master::archive::{unpack, Limits};
use master::instance::Fmu;
use master::Error;
use std::io::Write;
use std::path::Path;

fn refused(zip: &Path, limits: &Limits, expect: &str) {
    let dest = tempfile::tempdir().unwrap();
    let target = dest.path().join("fmu");
    std::fs::create_dir(&target).unwrap();
    let err = unpack(zip, &target, limits).expect_err("must be refused");
    let msg = err.to_string();
    assert!(matches!(err, Error::Archive { .. }), "{msg}");
    assert!(msg.contains(expect), "`{msg}` should mention `{expect}`");
    // Nothing at all written next to the target folder, and nothing inside for name checks.
    let outside: Vec<_> = std::fs::read_dir(dest.path()).unwrap().collect();
    assert_eq!(outside.len(), 1, "something was written beside the target");
}

#[test]
fn zip_slip_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("slip.fmu");
    zip_with(&z, &[("modelDescription.xml", b"<x/>"), ("resources/../../evil.txt", b"owned")]);
    refused(&z, &Limits::default(), "..");
    assert!(!d.path().join("evil.txt").exists());
}

#[test]
fn absolute_path_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("abs.fmu");
    let evil = d.path().join("abs-evil.txt");
    zip_with(&z, &[(evil.to_str().unwrap(), b"owned")]);
    refused(&z, &Limits::default(), "absolute path");
    assert!(!evil.exists());
}

#[test]
fn backslash_and_drive_letters_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("bs.fmu");
    zip_with(&z, &[("..\\evil.txt", b"x")]);
    refused(&z, &Limits::default(), "backslash");
    let z = d.path().join("drive.fmu");
    zip_with(&z, &[("C:/evil.txt", b"x")]);
    refused(&z, &Limits::default(), "drive letter");
}

#[test]
fn symlink_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("link.fmu");
    let f = std::fs::File::create(&z).unwrap();
    let mut w = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default();
    w.add_symlink("resources/passwd", "/etc/passwd", opts).unwrap();
    w.start_file("resources/passwd/../x", opts).unwrap();
    w.finish().unwrap();
    refused(&z, &Limits::default(), "symbolic link");
}

#[test]
fn zip_bomb_is_refused_on_the_bytes_actually_inflated() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("bomb.fmu");
    // 64 MiB of zeros deflate to ~64 KiB; the limit is set to 16 MiB for the test.
    let f = std::fs::File::create(&z).unwrap();
    let mut w = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    w.start_file("resources/zeros.bin", opts).unwrap();
    let block = vec![0u8; 1 << 20];
    for _ in 0..64 {
        w.write_all(&block).unwrap();
    }
    w.finish().unwrap();
    assert!(std::fs::metadata(&z).unwrap().len() < 1 << 20);
    let limits = Limits { max_total_bytes: 16 << 20, ..Limits::default() };
    refused(&z, &limits, "zip bomb");
}

#[test]
fn too_many_entries_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("many.fmu");
    let names: Vec<String> = (0..50).map(|i| format!("resources/{i}")).collect();
    let entries: Vec<(&str, &[u8])> = names.iter().map(|n| (n.as_str(), &b""[..])).collect();
    zip_with(&z, &entries);
    let limits = Limits { max_entries: 10, ..Limits::default() };
    refused(&z, &limits, "entries");
}

#[test]
fn duplicate_entries_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("dup.fmu");
    zip_with(&z, &[("a/b.txt", b"1"), ("a/./b.txt", b"2")]);
    let target = tempfile::tempdir().unwrap();
    let err = unpack(&z, target.path(), &Limits::default()).unwrap_err();
    assert!(err.to_string().contains("duplicate"), "{err}");
}

#[test]
fn a_good_archive_unpacks() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("ok.fmu");
    zip_with(&z, &[("modelDescription.xml", b"<x/>"), ("resources/data/a.txt", b"hello")]);
    let target = tempfile::tempdir().unwrap();
    let u = unpack(&z, target.path(), &Limits::default()).unwrap();
    assert_eq!(u.files, 2);
    assert_eq!(std::fs::read_to_string(target.path().join("resources/data/a.txt")).unwrap(), "hello");
}

#[test]
fn not_a_zip_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("junk.fmu");
    std::fs::write(&z, b"this is not a zip").unwrap();
    let err = Fmu::load(&z).unwrap_err();
    assert!(err.to_string().contains("not a valid zip"), "{err}");
    assert_eq!(err.exit_code(), 2);
}

#[test]
fn missing_binary_names_what_is_there() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("nobin.fmu");
    let md = model_description(
        "NoBin",
        r#"<ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>"#,
    );
    zip_with(&z, &[("modelDescription.xml", md.as_bytes()), ("binaries/win64/NoBin.dll", b"MZ")]);
    let err = Fmu::load(&z).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::Binary { .. }), "{msg}");
    assert!(msg.contains("binaries/linux64/NoBin.so") && msg.contains("win64"), "{msg}");
}

#[test]
fn a_broken_binary_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("badbin.fmu");
    let md = model_description(
        "Bad",
        r#"<ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>"#,
    );
    zip_with(&z, &[("modelDescription.xml", md.as_bytes()), ("binaries/linux64/Bad.so", b"not an ELF file")]);
    let err = Fmu::load(&z).unwrap_err();
    assert!(err.to_string().contains("cannot load"), "{err}");
}

#[test]
fn malformed_and_huge_model_descriptions_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("malformed.fmu");
    zip_with(
        &z,
        &[(
            "modelDescription.xml",
            b"<?xml version=\"1.0\"?>\n<fmiModelDescription fmiVersion=\"2.0\"\n  <oops",
        )],
    );
    let err = Fmu::load(&z).unwrap_err();
    assert!(matches!(err, Error::ModelDescription { .. }), "{err}");

    let z = d.path().join("huge.fmu");
    let big = vec![b' '; 2 << 20];
    zip_with(&z, &[("modelDescription.xml", &big)]);
    let limits = Limits { max_model_description_bytes: 1 << 20, ..Limits::default() };
    let err = master::archive::read_model_description(&z, &limits).unwrap_err();
    assert!(err.to_string().contains("larger than"), "{err}");
}
