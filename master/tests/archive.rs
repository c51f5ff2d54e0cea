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

/// Loading an FMU `name` of one output whose only binary is `binary` (path, bytes) fails.
fn load_with_binary(name: &str, binary: (&str, &[u8])) -> Error {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join(format!("{name}.fmu"));
    let md = model_description(
        name,
        r#"<ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>"#,
    );
    zip_with(&z, &[("modelDescription.xml", md.as_bytes()), binary]);
    Fmu::load(&z).unwrap_err()
}

#[test]
fn missing_binary_names_what_is_there() {
    let err = load_with_binary("NoBin", ("binaries/win64/NoBin.dll", b"MZ"));
    let msg = err.to_string();
    assert!(matches!(err, Error::Binary { .. }), "{msg}");
    assert!(msg.contains("binaries/linux64/NoBin.so") && msg.contains("win64"), "{msg}");
}

#[test]
fn a_broken_binary_is_a_clear_error() {
    let err = load_with_binary("Bad", ("binaries/linux64/Bad.so", b"not an ELF file"));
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

// ---- issue 19 -------------------------------------------------------------------------------

/// `resources/a` as a file and `resources/a/b` under it: unpacking failed half-way with
/// "creating .../resources/a: File exists", an I/O error (exit 4). Refused up front, either
/// order, as bad input naming both entries.
#[test]
fn a_path_that_is_both_a_file_and_a_folder_is_refused() {
    let d = tempfile::tempdir().unwrap();
    for (k, entries) in
        [[("resources/a", b"x"), ("resources/a/b", b"y")], [("resources/a/b", b"y"), ("resources/a", b"x")]]
            .iter()
            .enumerate()
    {
        let z = d.path().join(format!("clash{k}.fmu"));
        let entries: Vec<(&str, &[u8])> = entries.iter().map(|(n, b)| (*n, &b[..])).collect();
        zip_with(&z, &entries);
        refused(
            &z,
            &Limits::default(),
            "entry `resources/a` is a file, but entry `resources/a/b` needs a folder",
        );
        let err = Fmu::load(&z).unwrap_err();
        assert_eq!(err.exit_code(), 2, "{err}");
    }
}

/// `modelDescription.xml/` as a folder: reading it was an I/O error (exit 4).
#[test]
fn a_model_description_that_is_a_folder_is_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("mdfolder.fmu");
    let mut w = zip::ZipWriter::new(std::fs::File::create(&z).unwrap());
    w.add_directory("modelDescription.xml", zip::write::SimpleFileOptions::default()).unwrap();
    w.finish().unwrap();
    let err = Fmu::load(&z).unwrap_err();
    assert!(matches!(err, Error::Archive { .. }) && err.to_string().contains("is a folder"), "{err}");
    assert_eq!(err.exit_code(), 2);
    let err = master::archive::read_model_description(&z, &Limits::default()).unwrap_err();
    assert!(err.to_string().contains("no modelDescription.xml"), "{err}");
}

/// A missing archive is bad input (exit 2), as `cosim check` already said.
#[test]
fn a_missing_archive_is_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("nothere.fmu");
    for err in [
        Fmu::load(&z).unwrap_err(),
        master::archive::read_model_description(&z, &Limits::default()).unwrap_err(),
    ] {
        assert!(matches!(err, Error::Archive { .. }) && err.to_string().contains("nothere.fmu"), "{err}");
        assert_eq!(err.exit_code(), 2);
    }
}

/// A zip whose central directory lists `copies` more entries that all point at the local
/// header and data of `resources/k` (the overlapping-entry bomb: every entry inflates the one
/// compressed kernel). Built from a regular archive by copying its central-directory record.
fn overlapping_bomb(path: &Path, md: &[u8], kernel_mib: usize, copies: usize) {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    w.start_file("modelDescription.xml", opts).unwrap();
    w.write_all(md).unwrap();
    w.start_file("resources/k", opts).unwrap();
    let block = vec![0u8; 1 << 20];
    for _ in 0..kernel_mib {
        w.write_all(&block).unwrap();
    }
    let bytes = w.finish().unwrap().into_inner();
    let u16_at = |b: &[u8], i: usize| u16::from_le_bytes([b[i], b[i + 1]]) as usize;
    let u32_at = |b: &[u8], i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize;
    let eocd = bytes.len() - 22; // no archive comment
    assert_eq!(u32_at(&bytes, eocd), 0x0605_4b50);
    let (cd_size, cd_off) = (u32_at(&bytes, eocd + 12), u32_at(&bytes, eocd + 16));
    let cd = &bytes[cd_off..cd_off + cd_size];
    // Find the record of resources/k (fixed part 46 bytes, then name, extra, comment).
    let mut i = 0;
    let record = loop {
        let len = 46 + u16_at(cd, i + 28) + u16_at(cd, i + 30) + u16_at(cd, i + 32);
        if &cd[i + 46..i + 46 + u16_at(cd, i + 28)] == b"resources/k" {
            break cd[i..i + len].to_vec();
        }
        i += len;
    };
    let mut out = bytes[..cd_off + cd_size].to_vec();
    for c in 0..copies {
        let mut r = record.clone();
        r[46 + 10] = b'0' + c as u8; // resources/k -> resources/0, /1, ...: same length
        out.extend_from_slice(&r);
    }
    let entries = (2 + copies) as u16;
    let mut end = bytes[eocd..].to_vec();
    end[8..10].copy_from_slice(&entries.to_le_bytes());
    end[10..12].copy_from_slice(&entries.to_le_bytes());
    end[12..16].copy_from_slice(&((cd_size + copies * record.len()) as u32).to_le_bytes());
    out.extend_from_slice(&end);
    std::fs::write(path, out).unwrap();
}

/// The overlapping-entry bomb is refused before anything is inflated; `cosim info` reads the
/// XML straight from the archive and answers (it used to unpack everything first), and
/// `cosim check` refuses it as bad input.
#[test]
fn overlapping_entries_are_refused_and_info_reads_only_the_xml() {
    let d = tempfile::tempdir().unwrap();
    let z = d.path().join("overlap.fmu");
    let md = model_description(
        "Overlap",
        r#"<ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>"#,
    );
    overlapping_bomb(&z, md.as_bytes(), 4, 8);
    assert!(std::fs::metadata(&z).unwrap().len() < 64 << 10);
    refused(&z, &Limits::default(), "overlap in the archive");

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cosim")).arg("info").arg(&z).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("model:      Overlap") && stdout.contains("\ny "), "{stdout}");

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cosim")).arg("check").arg(&z).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(2), "{stdout}");
    assert!(stdout.contains("overlap"), "{stdout}");
}

/// Defence in depth behind the modelIdentifier check: a binary that resolves outside the
/// unpack folder (here through a symbolic link planted in the folder) is never loaded.
#[test]
fn a_binary_resolving_outside_the_unpack_folder_is_not_loaded() {
    let d = tempfile::tempdir().unwrap();
    let outside = d.path().join("outside");
    std::fs::create_dir(&outside).unwrap();
    std::fs::write(outside.join("M.so"), b"never loaded").unwrap();
    let dir = d.path().join("unpacked");
    std::fs::create_dir_all(dir.join("binaries")).unwrap();
    std::os::unix::fs::symlink(&outside, dir.join("binaries/linux64")).unwrap();
    let z = d.path().join("m.fmu");
    let md = model_description(
        "M",
        r#"<ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>"#,
    );
    zip_with(&z, &[("modelDescription.xml", md.as_bytes())]);
    let err = Fmu::load_into(&z, &dir, None, &Limits::default(), None).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::Binary { .. }) && msg.contains("outside the unpacked FMU"), "{msg}");
}
