//! The fixed parameters of the world: the gripper's geometry and force, the contact physics,
//! and the table. All lengths in metres, forces in newtons, masses in kilograms.

use super::WorldError;

/// The parallel gripper as the contact model sees it: two flat, rigid pads facing each other
/// across the closing axis (gripper frame, see the [module docs](super)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperModel {
    /// Largest distance between the pads (m). PG70: 0.069 (the 0–69 mm of the SMP driver, a
    /// millimetre inside the 70 mm nominal stroke).
    pub max_opening_m: f32,
    /// Pad length along the approach axis z (m), ending at the fingertip (the TCP plane).
    pub finger_pad_length_m: f32,
    /// Pad width along x (m).
    pub finger_pad_width_m: f32,
    /// Normal force each pad presses with once both touch (N). The PG70 is current limited;
    /// 40 N is a moderate setting (the datasheet maximum is quoted as 200 N, unverified).
    pub grip_force_n: f32,
}

impl Default for GripperModel {
    /// A Schunk PG70 with 30 mm × 16 mm flat jaws at 40 N.
    fn default() -> Self {
        Self {
            max_opening_m: 0.069,
            finger_pad_length_m: 0.03,
            finger_pad_width_m: 0.016,
            grip_force_n: 40.0,
        }
    }
}

impl GripperModel {
    /// Every field finite and positive.
    pub fn validate(&self) -> Result<(), WorldError> {
        positive("gripper.max_opening_m", self.max_opening_m)?;
        positive("gripper.finger_pad_length_m", self.finger_pad_length_m)?;
        positive("gripper.finger_pad_width_m", self.finger_pad_width_m)?;
        positive("gripper.grip_force_n", self.grip_force_n)
    }
}

/// Contact physics: Coulomb friction between pad and object, and gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Coulomb friction coefficient pad–object (dimensionless). 0.5: rubber-less aluminium jaws
    /// on plastic or cardboard, on the safe side. The friction cone half-angle is `atan(mu)`.
    pub mu: f32,
    /// Radius of the patch a pad presses into the object at a point or edge contact (m): the
    /// "soft finger" that still resists twisting when the geometric contact is a point. A
    /// face contact uses its real extent when that is larger (see [`Grasp`](super::Grasp)).
    pub contact_patch_radius_m: f32,
    /// Gravitational acceleration (m/s²), acting along base −z.
    pub gravity_m_s2: f32,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            mu: 0.5,
            contact_patch_radius_m: 0.005,
            gravity_m_s2: 9.81,
        }
    }
}

impl ContactParams {
    /// Every field finite and positive.
    pub fn validate(&self) -> Result<(), WorldError> {
        positive("contact.mu", self.mu)?;
        positive(
            "contact.contact_patch_radius_m",
            self.contact_patch_radius_m,
        )?;
        positive("contact.gravity_m_s2", self.gravity_m_s2)
    }

    /// Friction cone half-angle `atan(mu)` (degrees): 26.57° for `mu = 0.5`.
    pub fn friction_cone_deg(&self) -> f32 {
        self.mu.atan().to_degrees()
    }
}

/// The support an object can rest on: a horizontal, axis-aligned table top in the base frame,
/// and the floor around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableSurface {
    /// Height of the table top (m, base z).
    pub top_z_m: f32,
    /// Centre of the top, base x and y (m).
    pub center_m: [f32; 2],
    /// Extent of the top along base x and y (m).
    pub size_m: [f32; 2],
    /// Height of the floor (m, base z), below the top. Objects that fall beside the table end
    /// here.
    pub floor_z_m: f32,
}

impl TableSurface {
    /// Finite values, a positive size, the floor below the top.
    pub fn validate(&self) -> Result<(), WorldError> {
        finite("table.top_z_m", self.top_z_m)?;
        finite("table.center_m[0]", self.center_m[0])?;
        finite("table.center_m[1]", self.center_m[1])?;
        positive("table.size_m[0]", self.size_m[0])?;
        positive("table.size_m[1]", self.size_m[1])?;
        finite("table.floor_z_m", self.floor_z_m)?;
        if self.floor_z_m >= self.top_z_m {
            return Err(WorldError::InvalidParameter {
                field: "table.floor_z_m".into(),
                value: self.floor_z_m,
                expected: "below table.top_z_m",
            });
        }
        Ok(())
    }

    /// Whether the base-frame point `(x, y)` lies over the table top (edges included).
    pub fn covers(&self, x: f32, y: f32) -> bool {
        (x - self.center_m[0]).abs() <= 0.5 * self.size_m[0]
            && (y - self.center_m[1]).abs() <= 0.5 * self.size_m[1]
    }
}

pub(super) fn finite(field: &str, value: f32) -> Result<(), WorldError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(WorldError::InvalidParameter {
            field: field.into(),
            value,
            expected: "finite",
        })
    }
}

pub(super) fn positive(field: &str, value: f32) -> Result<(), WorldError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(WorldError::InvalidParameter {
            field: field.into(),
            value,
            expected: "finite and > 0",
        })
    }
}
