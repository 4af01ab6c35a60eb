//! Unit conversion between joint space (rad, rad/s) and the drive's units, as ros_canopen does by
//! default (reference 1.4): millidegree and millidegree per second,
//! `pos_to_device = rint(rad2deg(pos)*1000)`, `pos_from_device = deg2rad(obj6064)/1000`, the same
//! for velocities with 0x606C. `rad2deg(r) = r*180/π` and `deg2rad(d) = d*π/180` are written out
//! as ros_canopen writes them, so results match it bit for bit; `rint` rounds half to even.

use std::f64::consts::PI;

/// Why a value cannot be sent to a drive.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// NaN or infinite input.
    #[error("{what} {value} rad is not a finite number")]
    NonFinite { what: &'static str, value: f64 },
    /// The device value does not fit the drive's i32.
    #[error("{what} {value} rad is {device} millidegree, beyond the drive's i32 range")]
    OutOfRange {
        what: &'static str,
        value: f64,
        device: f64,
    },
}

fn rad2deg(r: f64) -> f64 {
    r * 180.0 / PI
}

fn deg2rad(d: f64) -> f64 {
    d * PI / 180.0
}

fn to_device(what: &'static str, value: f64) -> Result<i32, UnitError> {
    if !value.is_finite() {
        return Err(UnitError::NonFinite { what, value });
    }
    let device = (rad2deg(value) * 1000.0).round_ties_even();
    if device < f64::from(i32::MIN) || device > f64::from(i32::MAX) {
        return Err(UnitError::OutOfRange {
            what,
            value,
            device,
        });
    }
    // In range and integral: the cast is exact.
    Ok(device as i32)
}

/// A joint position in rad as the drive's position (millidegree, for 0x607A / 0x60C1:01):
/// `rint(rad2deg(pos)*1000)`.
pub fn pos_to_device(rad: f64) -> Result<i32, UnitError> {
    to_device("position", rad)
}

/// A drive position (0x6064, millidegree) in rad: `deg2rad(obj6064)/1000`.
pub fn pos_from_device(mdeg: i32) -> f64 {
    deg2rad(f64::from(mdeg)) / 1000.0
}

/// A joint velocity in rad/s as the drive's velocity (millidegree/s): `rint(rad2deg(vel)*1000)`.
pub fn vel_to_device(rad_s: f64) -> Result<i32, UnitError> {
    to_device("velocity", rad_s)
}

/// A drive velocity (0x606C, millidegree/s) in rad/s: `deg2rad(obj606C)/1000`.
pub fn vel_from_device(mdeg_s: i32) -> f64 {
    deg2rad(f64::from(mdeg_s)) / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_values() {
        assert_eq!(pos_to_device(0.0), Ok(0));
        assert_eq!(pos_to_device(PI), Ok(180_000));
        assert_eq!(pos_to_device(-PI / 2.0), Ok(-90_000));
        assert_eq!(pos_to_device(1.0), Ok(57_296));
        assert_eq!(vel_to_device(0.5), Ok(28_648));
        // ros_canopen's formula, bit for bit: 180000·π/180/1000 is one ulp above π.
        assert_eq!(pos_from_device(180_000), 180_000.0 * PI / 180.0 / 1000.0);
        assert!((pos_from_device(180_000) - PI).abs() < 1e-15);
        assert!((pos_from_device(-90_000) + PI / 2.0).abs() < 1e-15);
        assert_eq!(vel_from_device(1000), 1000.0 * PI / 180.0 / 1000.0);
    }

    #[test]
    fn rounding_is_half_to_even() {
        // Inputs whose millidegree value is exactly k + 0.5 go to the even neighbour, as C rint.
        let mut ties = 0;
        for k in -50i32..50 {
            let rad = deg2rad((f64::from(k) + 0.5) / 1000.0);
            if rad2deg(rad) * 1000.0 == f64::from(k) + 0.5 {
                ties += 1;
                let even = if k % 2 == 0 { k } else { k + 1 };
                assert_eq!(pos_to_device(rad), Ok(even), "{k}.5");
            }
        }
        assert!(ties > 10, "only {ties} exact ties found");
        assert_eq!(pos_to_device(deg2rad(0.0004)), Ok(0));
        assert_eq!(pos_to_device(deg2rad(0.0006)), Ok(1));
    }

    #[test]
    fn non_finite_and_out_of_range_are_refused() {
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(
                pos_to_device(v),
                Err(UnitError::NonFinite {
                    what: "position",
                    ..
                })
            ));
        }
        assert_eq!(
            vel_to_device(f64::NAN).unwrap_err().to_string(),
            "velocity NaN rad is not a finite number"
        );
        // i32::MAX millidegree is about 37480 rad.
        assert!(matches!(
            pos_to_device(40_000.0),
            Err(UnitError::OutOfRange { .. })
        ));
        assert!(pos_to_device(-40_000.0).is_err());
        assert!(pos_to_device(37_000.0).is_ok());
        assert!(pos_to_device(f64::MAX).is_err());
    }

    proptest! {
        #[test]
        fn device_values_round_trip(mdeg in any::<i32>()) {
            prop_assert_eq!(pos_to_device(pos_from_device(mdeg)), Ok(mdeg));
            prop_assert_eq!(vel_to_device(vel_from_device(mdeg)), Ok(mdeg));
        }

        #[test]
        fn joint_values_round_trip_within_half_a_millidegree(rad in -30.0f64..30.0) {
            let back = pos_from_device(pos_to_device(rad).unwrap());
            prop_assert!((back - rad).abs() <= deg2rad(0.0005) * 1.000_001);
        }

        #[test]
        fn any_input_gives_a_value_or_an_error(rad in any::<f64>()) {
            let _ = pos_to_device(rad);
            let _ = vel_to_device(rad);
        }
    }
}
