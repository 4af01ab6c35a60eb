//! The point type every cloud is made of (thesis 1.1: Kinect XYZRGB points).

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// One point of a cloud: position in metres and packed colour.
///
/// `rgb` packs 8-bit channels as `0x00RRGGBB` (PCL's `rgb`/`rgba` layout, alpha in the top
/// byte where a file had one). An invalid pixel of an organized cloud has `x = y = z = NaN`;
/// it keeps its slot so the 640×480 grid stays a grid.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("autodidact::PointXYZRGB")]
#[repr(C)]
pub struct PointXYZRGB {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub rgb: u32,
}

impl Default for PointXYZRGB {
    /// An invalid point (NaN position, black), so a freshly allocated organized cloud is all
    /// "no data" until filled.
    fn default() -> Self {
        Self::INVALID
    }
}

impl PointXYZRGB {
    /// The "no data" pixel of an organized cloud.
    pub const INVALID: Self = Self {
        x: f32::NAN,
        y: f32::NAN,
        z: f32::NAN,
        rgb: 0,
    };

    pub const fn new(x: f32, y: f32, z: f32, rgb: u32) -> Self {
        Self { x, y, z, rgb }
    }

    /// True when all three coordinates are finite (not NaN, not ±∞).
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }

    pub fn position(&self) -> [f32; 3] {
        [self.x, self.y, self.z]
    }

    /// Colour as `(r, g, b)` bytes.
    pub fn rgb_bytes(&self) -> (u8, u8, u8) {
        (
            (self.rgb >> 16) as u8,
            (self.rgb >> 8) as u8,
            self.rgb as u8,
        )
    }

    pub fn pack_rgb(r: u8, g: u8, b: u8) -> u32 {
        (u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b)
    }

    /// Bitwise equality: unlike `==`, two NaN pixels compare equal. Use it to check that a
    /// cloud survived a file or IPC round trip unchanged.
    pub fn bits_eq(&self, other: &Self) -> bool {
        self.x.to_bits() == other.x.to_bits()
            && self.y.to_bits() == other.y.to_bits()
            && self.z.to_bits() == other.z.to_bits()
            && self.rgb == other.rgb
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_is_sixteen_bytes_without_padding() {
        assert_eq!(std::mem::size_of::<PointXYZRGB>(), 16);
        assert_eq!(std::mem::align_of::<PointXYZRGB>(), 4);
    }

    #[test]
    fn default_point_is_invalid() {
        let p = PointXYZRGB::default();
        assert!(!p.is_finite());
        assert!(p.bits_eq(&PointXYZRGB::INVALID));
    }

    #[test]
    fn rgb_packs_and_unpacks() {
        let c = PointXYZRGB::pack_rgb(0x12, 0x34, 0x56);
        assert_eq!(c, 0x0012_3456);
        assert_eq!(
            PointXYZRGB::new(0.0, 0.0, 0.0, c).rgb_bytes(),
            (0x12, 0x34, 0x56)
        );
    }

    #[test]
    fn bits_eq_treats_nan_as_equal_and_distinguishes_values() {
        let a = PointXYZRGB::new(1.0, f32::NAN, 3.0, 7);
        assert!(a.bits_eq(&a));
        assert_ne!(a, a); // PartialEq follows IEEE: NaN != NaN
        assert!(!a.bits_eq(&PointXYZRGB::new(1.0, f32::NAN, 3.5, 7)));
        assert!(PointXYZRGB::new(1.0, 2.0, 3.0, 0).is_finite());
    }

    #[test]
    fn zero_copy_type_name_is_stable() {
        // The type name is part of the service contract: renaming it breaks running peers.
        assert_eq!(
            unsafe { PointXYZRGB::type_name() },
            "autodidact::PointXYZRGB"
        );
    }
}
