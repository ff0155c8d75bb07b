//! Unit conversions between XM430-W350 raw register values and SI units (e-Manual
//! XM430-W350 page; `docs/robot.md` §2). All maths in `f32` without transcendental calls,
//! rounding through `libm` so native and wasm agree bit for bit.

use core::f32::consts::PI;

/// Encoder pulses per output revolution.
pub const PULSES_PER_REV: i32 = 4096;
/// Raw position of the centre (0 rad).
pub const CENTRE: i32 = 2048;
/// Radians per pulse: 2π / 4096.
pub const RAD_PER_PULSE: f32 = 2.0 * PI / 4096.0;
/// rpm per Velocity unit.
pub const RPM_PER_UNIT: f32 = 0.229;
/// rev/min² per Profile Acceleration unit.
pub const REV_PER_MIN2_PER_UNIT: f32 = 214.577;
/// Amperes per Current unit (2.69 mA).
pub const AMP_PER_UNIT: f32 = 0.00269;
/// Volts per voltage unit.
pub const VOLT_PER_UNIT: f32 = 0.1;
/// Percent per PWM unit.
pub const PERCENT_PER_PWM_UNIT: f32 = 0.113;

fn round_to_i32(x: f32) -> i32 {
    // `as` saturates for out-of-range floats and maps NaN to 0: no UB, no panic.
    libm::roundf(x) as i32
}

/// Position ticks → radians (2048 = 0 rad).
#[must_use]
pub fn ticks_to_rad(ticks: i32) -> f32 {
    // In f64 so a raw value near i32::MIN from the bus cannot overflow the subtraction;
    // i32 → f64 is exact and the product is rounded once to f32, so for every tick within
    // ±2²⁴ of the centre this equals the plain f32 product.
    ((f64::from(ticks) - f64::from(CENTRE)) * f64::from(RAD_PER_PULSE)) as f32
}

/// Radians → nearest position tick.
#[must_use]
pub fn rad_to_ticks(rad: f32) -> i32 {
    round_to_i32(rad / RAD_PER_PULSE).saturating_add(CENTRE)
}

/// Velocity units → rad/s (0.229 rpm each).
#[must_use]
pub fn velocity_to_rad_s(raw: i32) -> f32 {
    raw as f32 * RPM_PER_UNIT * 2.0 * PI / 60.0
}

/// rad/s → nearest velocity unit.
#[must_use]
pub fn rad_s_to_velocity(rad_s: f32) -> i32 {
    round_to_i32(rad_s * 60.0 / (2.0 * PI * RPM_PER_UNIT))
}

/// Velocity units → rpm.
#[must_use]
pub fn velocity_to_rpm(raw: i32) -> f32 {
    raw as f32 * RPM_PER_UNIT
}

/// Profile Acceleration units → rad/s² (214.577 rev/min² each).
#[must_use]
pub fn acceleration_to_rad_s2(raw: i32) -> f32 {
    raw as f32 * REV_PER_MIN2_PER_UNIT * 2.0 * PI / 3600.0
}

/// rad/s² → nearest Profile Acceleration unit.
#[must_use]
pub fn rad_s2_to_acceleration(rad_s2: f32) -> i32 {
    round_to_i32(rad_s2 * 3600.0 / (2.0 * PI * REV_PER_MIN2_PER_UNIT))
}

/// Current units → amperes.
#[must_use]
pub fn current_to_amps(raw: i32) -> f32 {
    raw as f32 * AMP_PER_UNIT
}

/// Amperes → nearest current unit.
#[must_use]
pub fn amps_to_current(amps: f32) -> i32 {
    round_to_i32(amps / AMP_PER_UNIT)
}

/// Voltage units (Present Input Voltage, limits) → volts.
#[must_use]
pub fn voltage_to_volts(raw: i32) -> f32 {
    raw as f32 * VOLT_PER_UNIT
}

/// PWM units → percent of full duty.
#[must_use]
pub fn pwm_to_percent(raw: i32) -> f32 {
    raw as f32 * PERCENT_PER_PWM_UNIT
}

/// Present Temperature is already in °C; provided so callers need no magic.
#[must_use]
pub fn temperature_to_celsius(raw: i32) -> f32 {
    raw as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_values() {
        assert_eq!(ticks_to_rad(2048), 0.0);
        assert!((ticks_to_rad(4096) - PI).abs() < 1e-6);
        assert!((ticks_to_rad(0) + PI).abs() < 1e-6);
        assert!((ticks_to_rad(2049) - 0.001_533_98).abs() < 1e-7);
        assert_eq!(rad_to_ticks(PI / 2.0), 3072);
        // 1 unit = 0.023981 rad/s (robot.md); 46 rpm no-load ≈ 200 units.
        assert!((velocity_to_rad_s(1) - 0.023_981).abs() < 1e-6);
        assert_eq!(rad_s_to_velocity(velocity_to_rad_s(200)), 200);
        assert!((acceleration_to_rad_s2(1) - 0.374_514).abs() < 1e-5);
        assert!((current_to_amps(200) - 0.538).abs() < 1e-6);
        assert!((voltage_to_volts(120) - 12.0).abs() < 1e-6);
        assert_eq!(amps_to_current(0.538), 200);
        assert_eq!(rad_to_ticks(f32::NAN), CENTRE);
        // Extreme raw values from a corrupt reply convert without overflow.
        assert!(ticks_to_rad(i32::MIN) < -3.0e6 && ticks_to_rad(i32::MAX) > 3.0e6);
    }

    proptest! {
        #[test]
        fn ticks_round_trip(t in -1_048_575i32..=1_048_575) {
            prop_assert_eq!(rad_to_ticks(ticks_to_rad(t)), t);
        }

        #[test]
        fn accel_round_trip(a in 0i32..=32767) {
            prop_assert_eq!(rad_s2_to_acceleration(acceleration_to_rad_s2(a)), a);
        }
    }
}
