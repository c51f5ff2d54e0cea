//! The enumerated parameters' numbers are an interface (docs/fmus.md, study files, other tools'
//! SSPs): each index means the behaviour documented for it, and nothing else. Written out here,
//! not derived from `Choice::ALL`, so reordering or dropping a choice fails.

use models::controller::{AntiWindup, ControlMode, RetractPolicy, SpeedEstimator};
use models::params::Choice;
use models::pins::PinMode;
use models::rotor::{ContactLaw, DriveMode, FrictionLaw};

fn pinned<C: Choice + std::fmt::Debug>(documented: &[C]) {
    assert_eq!(C::ALL.len(), documented.len(), "{}: another number of choices", C::NAME);
    for (k, c) in documented.iter().enumerate() {
        assert_eq!(C::from_index(k as i32), Ok(*c), "{} = {k}", C::NAME);
        assert_eq!(c.index(), k as i32, "{:?}", c);
    }
    let n = documented.len() as i32;
    for bad in [-1, n, i32::MAX] {
        let e = C::from_index(bad).unwrap_err();
        assert_eq!(e.name, C::NAME);
        assert!(e.allowed.contains(&format!("{} (", n - 1)), "{}", e.allowed);
    }
    assert_eq!(C::PARAM.bounds.max, f64::from(n - 1));
}

#[test]
fn each_index_is_the_documented_choice() {
    pinned(&[DriveMode::Torque, DriveMode::Speed, DriveMode::Prescribed]);
    pinned(&[ContactLaw::Linear, ContactLaw::Restitution]);
    pinned(&[FrictionLaw::Regularised, FrictionLaw::Stick]);
    pinned(&[PinMode::Command, PinMode::Length]);
    pinned(&[RetractPolicy::Standstill, RetractPolicy::AfterHold]);
    pinned(&[ControlMode::Alarm, ControlMode::Length]);
    pinned(&[AntiWindup::Clamp, AntiWindup::BackCalculation]);
    pinned(&[
        SpeedEstimator::SampleCount,
        SpeedEstimator::EdgeTiming,
        SpeedEstimator::TrackSampleCount,
        SpeedEstimator::TrackEdgeTiming,
    ]);
}
