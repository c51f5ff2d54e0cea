//! Property tests of the FMU-state deserializer (issue 9, item 4): `snapshot::decode` must never
//! panic, must refuse every blob except exactly the valid one (arbitrary bytes, truncations, bit
//! flips, splices, a foreign GUID), and `encode` / `decode` must round-trip any model state.
//!
//! Short run (CI, the default 256 cases per property, a few seconds):
//!     cargo test -p fmi2-export --test snapshot_fuzz
//! Long run:
//!     PROPTEST_CASES=100000 cargo test -p fmi2-export --test snapshot_fuzz -- --nocapture
//! Each property prints how many cases it ran (one or more `decode` calls each).

use fmi2_export::Core;
use fmi2_export::Phase;
use fmu_dahlquist::Dahlquist;
use fmu_model::snapshot::{self, FORMAT_VERSION, MAGIC};
use fmu_model::{Model, Value};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use std::cell::Cell;

fn guid() -> String {
    fmi2_export::description::guid::<Dahlquist>().expect("guid")
}

/// Parameters and history of a Dahlquist state, applied through its own variable table.
#[derive(Debug, Clone)]
struct Spec {
    k: f64,
    x0: f64,
    u: f64,
    frozen: bool,
    label: String,
    steps: Vec<f64>,
    phase: u8,
    time: f64,
    start: f64,
    stop: Option<f64>,
    dirty: bool,
}

fn spec() -> impl Strategy<Value = Spec> {
    (
        (0.0..1e3f64, -1e6..1e6f64, -1e6..1e6f64, any::<bool>(), any::<String>()),
        (prop::collection::vec(1e-6..1.0f64, 0..5), 0u8..5, -1e9..1e9f64, -1e9..1e9f64),
        (prop::option::of(-1e9..1e9f64), any::<bool>()),
    )
        .prop_map(|((k, x0, u, frozen, label), (steps, phase, time, start), (stop, dirty))| Spec {
            k,
            x0,
            u,
            frozen,
            label,
            steps,
            phase,
            time,
            start,
            // fmi2SetupExperiment takes a stop time after the start only: a state holds no other.
            stop: stop.map(|d| start + d.abs()),
            dirty,
        })
}

fn build(s: &Spec) -> Core<Dahlquist> {
    let mut m = Dahlquist::new();
    let vars = Dahlquist::variables();
    let set = |m: &mut Dahlquist, name: &str, v: Value| {
        vars.iter().find(|x| x.name == name).expect(name).set(m, v).expect(name);
    };
    set(&mut m, "k", Value::Real(s.k));
    set(&mut m, "x0", Value::Real(s.x0));
    set(&mut m, "u", Value::Real(s.u));
    set(&mut m, "frozen", Value::Boolean(s.frozen));
    set(&mut m, "label", Value::String(s.label.clone()));
    m.exit_initialization(s.start).unwrap();
    let mut t = s.start;
    for &h in &s.steps {
        m.do_step(t, h).unwrap();
        t += h;
    }
    let phase = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::Terminated,
        Phase::Error,
    ][s.phase as usize];
    Core { model: m, phase, time: s.time, start_time: s.start, stop_time: s.stop, dirty: s.dirty }
}

fn valid_blob() -> Vec<u8> {
    let spec = Spec {
        k: 3.0,
        x0: 1.0,
        u: 0.5,
        frozen: false,
        label: "fuzz % %s \u{e9}".into(),
        steps: vec![0.01, 0.02, 0.03],
        phase: 2,
        time: 0.06,
        start: 0.0,
        stop: Some(2.0),
        dirty: false,
    };
    snapshot::encode(&build(&spec), MAGIC, &guid()).unwrap()
}

/// decode in a way that would also catch a panic (decode runs inside `catch_unwind` in the FFI,
/// but a panic there is still a bug: the message would be "internal error").
fn decode(bytes: &[u8]) -> Result<Core<Dahlquist>, String> {
    match std::panic::catch_unwind(|| snapshot::decode::<Dahlquist, Phase>(bytes, MAGIC, &guid())) {
        Ok(r) => r,
        Err(_) => panic!(
            "snapshot::decode panicked on {} bytes: {:02x?}",
            bytes.len(),
            &bytes[..bytes.len().min(64)]
        ),
    }
}

fn reencode(c: &Core<Dahlquist>) -> Vec<u8> {
    snapshot::encode(c, MAGIC, &guid()).unwrap()
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// A blob with a correct checksum around any payload (what a hostile writer can produce).
fn with_checksum(guid: &[u8], payload: &[u8]) -> Vec<u8> {
    with_state_version(Dahlquist::STATE_VERSION, guid, payload)
}

fn with_state_version(state: u32, guid: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&state.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// A blob from a build whose state layout differs (same GUID, other state version) is refused
/// with both versions named, even with an intact checksum.
#[test]
fn another_state_version_is_refused() {
    let blob = valid_blob();
    // The payload sits after magic, format, state version, GUID length and GUID, and its length.
    let g = guid();
    let at = 8 + 4 + 4 + 4 + g.len();
    let plen = u64::from_le_bytes(blob[at..at + 8].try_into().unwrap()) as usize;
    let payload = &blob[at + 8..at + 8 + plen];
    assert_eq!(with_state_version(Dahlquist::STATE_VERSION, g.as_bytes(), payload), blob);
    let other = with_state_version(Dahlquist::STATE_VERSION + 1, g.as_bytes(), payload);
    let Err(err) = decode(&other) else { panic!("a blob of another state version was accepted") };
    assert!(err.contains(&format!("state version {}", Dahlquist::STATE_VERSION + 1)), "{err}");
}

fn run<S: Strategy>(name: &str, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>) {
    let fed = Cell::new(0u64);
    // Config::default() takes PROPTEST_CASES from the environment; no failure files in the tree.
    let mut runner = TestRunner::new(Config { failure_persistence: None, ..Config::default() });
    let result = runner.run(&strategy, |v| {
        fed.set(fed.get() + 1);
        test(v)
    });
    eprintln!("snapshot_fuzz {name}: {} cases", fed.get());
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

#[test]
fn the_valid_blob_decodes_and_reencodes_identically() {
    let blob = valid_blob();
    let core = decode(&blob).expect("the valid blob must decode");
    assert_eq!(reencode(&core), blob);
    assert_eq!(core.phase, Phase::StepComplete);
    assert_eq!(core.time, 0.06);
    assert_eq!(core.stop_time, Some(2.0));
}

#[test]
fn every_truncation_and_every_single_bit_flip_is_refused() {
    let blob = valid_blob();
    let mut n = 0u64;
    for len in 0..blob.len() {
        assert!(decode(&blob[..len]).is_err(), "truncation to {len} bytes accepted");
        n += 1;
    }
    for i in 0..blob.len() {
        for bit in 0..8 {
            let mut b = blob.clone();
            b[i] ^= 1 << bit;
            assert!(decode(&b).is_err(), "bit {bit} of byte {i} flipped: accepted");
            n += 1;
        }
    }
    for extra in [&[0u8][..], &[0xff], &blob[..]] {
        let mut b = blob.clone();
        b.extend_from_slice(extra);
        assert!(decode(&b).is_err(), "trailing bytes accepted");
        n += 1;
    }
    eprintln!("snapshot_fuzz exhaustive truncations and bit flips: {n} cases");
}

#[test]
fn arbitrary_bytes_are_refused() {
    run("arbitrary bytes", prop::collection::vec(any::<u8>(), 0..4096), |bytes| {
        prop_assert!(decode(&bytes).is_err());
        Ok(())
    });
}

#[test]
fn arbitrary_bytes_behind_a_valid_header_are_refused() {
    let g = guid();
    let mut header = Vec::new();
    header.extend_from_slice(MAGIC);
    header.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    header.extend_from_slice(&Dahlquist::STATE_VERSION.to_le_bytes());
    header.extend_from_slice(&(g.len() as u32).to_le_bytes());
    header.extend_from_slice(g.as_bytes());
    run("random tail behind a valid header", prop::collection::vec(any::<u8>(), 0..1024), |tail| {
        let mut b = header.clone();
        b.extend_from_slice(&tail);
        prop_assert!(decode(&b).is_err());
        Ok(())
    });
}

#[test]
fn random_payloads_with_a_correct_checksum_never_panic() {
    // The checksum guards against corruption, not forgery: a correctly checksummed payload reaches
    // postcard. It must then be refused or decode to a state that re-encodes to itself.
    let g = guid();
    let valid = valid_blob();
    let plen_at = 16 + g.len();
    let payload = valid[plen_at + 8..valid.len() - 8].to_vec();
    run(
        "checksummed random or mutated payloads",
        (
            prop::collection::vec(any::<u8>(), 0..512),
            prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
            any::<bool>(),
        ),
        |(random, edits, use_random)| {
            let mut p = if use_random { random } else { payload.clone() };
            for (i, v) in edits {
                if !p.is_empty() {
                    let k = i.index(p.len());
                    p[k] = v;
                }
            }
            let blob = with_checksum(g.as_bytes(), &p);
            if let Ok(core) = decode(&blob) {
                // accepted: it must be a real state; postcard may ignore trailing payload bytes
                let again = reencode(&core);
                prop_assert!(decode(&again).is_ok());
            }
            Ok(())
        },
    );
}

#[test]
fn mutations_of_a_valid_blob_are_refused() {
    let blob = valid_blob();
    #[derive(Debug, Clone)]
    enum Edit {
        Flip(prop::sample::Index, u8),
        Set(prop::sample::Index, u8),
        Truncate(prop::sample::Index),
        Insert(prop::sample::Index, u8),
        Delete(prop::sample::Index),
        Splice(prop::sample::Index, Vec<u8>),
    }
    let edit = prop_oneof![
        (any::<prop::sample::Index>(), 1u8..=255).prop_map(|(i, m)| Edit::Flip(i, m)),
        (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, v)| Edit::Set(i, v)),
        any::<prop::sample::Index>().prop_map(Edit::Truncate),
        (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, v)| Edit::Insert(i, v)),
        any::<prop::sample::Index>().prop_map(Edit::Delete),
        (any::<prop::sample::Index>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, v)| Edit::Splice(i, v)),
    ];
    run("mutations of the valid blob", prop::collection::vec(edit, 1..5), |edits| {
        let mut b = blob.clone();
        for e in &edits {
            if b.is_empty() {
                break;
            }
            match e {
                Edit::Flip(i, m) => {
                    let k = i.index(b.len());
                    b[k] ^= m;
                }
                Edit::Set(i, v) => {
                    let k = i.index(b.len());
                    b[k] = *v;
                }
                Edit::Truncate(i) => b.truncate(i.index(b.len())),
                Edit::Insert(i, v) => {
                    let k = i.index(b.len() + 1);
                    b.insert(k, *v)
                }
                Edit::Delete(i) => {
                    let k = i.index(b.len());
                    b.remove(k);
                }
                Edit::Splice(i, v) => {
                    let k = i.index(b.len());
                    let end = (k + v.len()).min(b.len());
                    b.splice(k..end, v.iter().copied());
                }
            }
        }
        let r = decode(&b);
        if b == blob {
            prop_assert!(r.is_ok(), "the unchanged blob was refused");
        } else {
            prop_assert!(r.is_err(), "a mutated blob was accepted: {edits:?}");
        }
        Ok(())
    });
}

#[test]
fn any_state_round_trips_and_is_bound_to_its_guid() {
    run("round trips", spec(), |s| {
        let core = build(&s);
        let blob = snapshot::encode(&core, MAGIC, &guid()).map_err(TestCaseError::fail)?;
        let back = decode(&blob).map_err(TestCaseError::fail)?;
        prop_assert_eq!(reencode(&back), blob.clone(), "re-encoding differs");
        prop_assert_eq!(back.phase, core.phase);
        prop_assert_eq!(back.time.to_bits(), core.time.to_bits());
        prop_assert_eq!(back.stop_time.map(f64::to_bits), core.stop_time.map(f64::to_bits));
        // the same bytes are refused by an FMU with another GUID
        let other = "{00000000-0000-0000-0000-000000000000}";
        prop_assert!(
            snapshot::decode::<Dahlquist, Phase>(&blob, MAGIC, other).is_err(),
            "accepted under another GUID"
        );
        // and a blob written for another GUID is refused by this one
        let foreign = snapshot::encode(&core, MAGIC, other).map_err(TestCaseError::fail)?;
        prop_assert!(decode(&foreign).is_err(), "a foreign GUID's blob was accepted");
        Ok(())
    });
}
