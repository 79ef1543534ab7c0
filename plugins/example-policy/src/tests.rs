//! The law against a quasi-static surface, its bounds, and its parameter errors.

use super::*;

fn observing(f_ext: [f32; 3]) -> [f32; 36] {
    let mut x = [0.0; 36];
    x[..3].copy_from_slice(&f_ext);
    x
}

#[test]
fn the_push_settles_where_the_contact_force_meets_the_target() -> Result<(), String> {
    let mut p = ForceTracking::create(r#"{"target_force_n": 6, "rate_hz": 100}"#)?;
    // A surface that pushes back with what it was pushed with last call (quasi-static).
    let mut push = 0.0f32;
    for _ in 0..2000 {
        push = p.act(&observing([0.0, 0.0, -push]))?[2];
    }
    assert!((push - 6.0).abs() < 1e-3, "{push}");
    // Free of contact, the push grows (integral) up to the bound and no further.
    for _ in 0..2000 {
        push = p.act(&observing([0.0; 3]))?[2];
    }
    assert_eq!(push, 20.0);
    // No wind-up: back on the surface, it returns to the target within a second of calls.
    for _ in 0..100 {
        push = p.act(&observing([0.0, 0.0, -push]))?[2];
    }
    assert!((push - 6.0).abs() < 0.5, "{push}");
    Ok(())
}

#[test]
fn it_yields_sideways_and_never_pulls() -> Result<(), String> {
    let mut p = ForceTracking::create(r#"{"lateral_compliance": 0.5}"#)?;
    let out = p.act(&observing([4.0, -2.0, -100.0]))?;
    assert_eq!(&out[..2], &[2.0, -1.0]);
    assert_eq!(out[2], 0.0, "pressed far harder than the target: no pull, only no push");
    Ok(())
}

#[test]
fn bad_parameters_name_the_key() {
    let e = ForceTracking::create(r#"{"target_force_n": 30}"#).err().expect("above max_force_n");
    assert_eq!(e, "parameter `target_force_n`: must lie in [0, 20], got 30");
    let e = ForceTracking::create(r#"{"target_force": 3}"#).err().expect("misspelt");
    assert!(e.starts_with("parameter `target_force`: unknown"), "{e}");
    let e = ForceTracking::create(r#"{"rate_hz": "fast"}"#).err().expect("a string");
    assert_eq!(e, "parameter `rate_hz`: expected a number, got a string");
}

#[test]
fn a_non_finite_observation_is_an_error_not_an_action() -> Result<(), String> {
    let mut p = ForceTracking::create("{}")?;
    assert!(p.act(&observing([0.0, f32::NAN, 0.0])).is_err());
    Ok(())
}
