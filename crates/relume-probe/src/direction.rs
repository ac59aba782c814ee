//! Unit directions and the rotations that place a probe in the world.

use glam::{Mat3, Vec3};

/// A unit-length vector in relume's world frame (right-handed, +Y up).
///
/// It can only be made by normalising, so every holder may rely on `|d| = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direction(Vec3);

impl Direction {
    /// +X.
    pub const X: Direction = Direction(Vec3::X);
    /// +Y, up.
    pub const Y: Direction = Direction(Vec3::Y);
    /// +Z, the centre of an OpenEXR lat-long map.
    pub const Z: Direction = Direction(Vec3::Z);
    /// −X.
    pub const NEG_X: Direction = Direction(Vec3::NEG_X);
    /// −Y, down.
    pub const NEG_Y: Direction = Direction(Vec3::NEG_Y);
    /// −Z.
    pub const NEG_Z: Direction = Direction(Vec3::NEG_Z);

    /// Normalises `v`; `None` when it is zero or not finite.
    pub fn new(v: Vec3) -> Option<Direction> {
        let len = v.length();
        (len.is_finite() && len > 0.0).then(|| Direction(v / len))
    }

    /// Wraps a vector the caller has built to be unit length analytically (a formula like
    /// (sin φ sin θ, cos θ, −cos φ sin θ)), so hot loops skip a square root and a division.
    pub(crate) fn from_unit(v: Vec3) -> Direction {
        debug_assert!((v.length() - 1.0).abs() < 1e-4, "not unit: {v}");
        Direction(v)
    }

    /// The direction with spherical angles `theta` from +Y and `phi` measured like the
    /// OpenEXR lat-long longitude (0 toward −Z, π/2 toward +X).
    pub fn from_polar(theta: f32, phi: f32) -> Direction {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        // Already unit length up to rounding; normalise anyway to keep the invariant exact.
        Direction::new(crate::mapping::latlong::direction(st, ct, sp, cp)).unwrap_or(Direction::Y)
    }

    /// The unit vector.
    pub fn vec(self) -> Vec3 {
        self.0
    }

    /// The x component.
    pub fn x(self) -> f32 {
        self.0.x
    }
    /// The y component.
    pub fn y(self) -> f32 {
        self.0.y
    }
    /// The z component.
    pub fn z(self) -> f32 {
        self.0.z
    }

    /// Cosine of the angle between two directions.
    pub fn dot(self, other: Direction) -> f32 {
        self.0.dot(other.0)
    }

    /// The angle to `other` in radians, accurate for small angles too.
    pub fn angle_to(self, other: Direction) -> f32 {
        let cross = self.0.cross(other.0).length();
        cross.atan2(self.0.dot(other.0))
    }

    /// This direction rotated by `rotation`, which must be a rotation matrix.
    pub fn rotated(self, rotation: &Rotation) -> Direction {
        // A rotation keeps unit length (to rounding), so no renormalisation is needed.
        Direction(rotation.0 * self.0)
    }
}

/// A proper rotation of world space. Built only from rotations, so it never scales or mirrors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotation(Mat3);

impl Default for Rotation {
    fn default() -> Self {
        Rotation::IDENTITY
    }
}

impl Rotation {
    /// No rotation.
    pub const IDENTITY: Rotation = Rotation(Mat3::IDENTITY);

    /// A rotation by `degrees` about +Y, counter-clockwise seen from above (right-hand rule):
    /// a yaw of 90° takes +Z to +X.
    pub fn yaw_degrees(degrees: f32) -> Rotation {
        Rotation(Mat3::from_rotation_y(degrees.to_radians()))
    }

    /// Rotations about X, then Y, then Z, in degrees (the world-fixed axes, applied in that order).
    pub fn euler_xyz_degrees(x: f32, y: f32, z: f32) -> Rotation {
        Rotation(
            Mat3::from_rotation_z(z.to_radians())
                * Mat3::from_rotation_y(y.to_radians())
                * Mat3::from_rotation_x(x.to_radians()),
        )
    }

    /// `self` after `first`: applying the result equals applying `first`, then `self`.
    pub fn after(self, first: Rotation) -> Rotation {
        Rotation(self.0 * first.0)
    }

    /// Whether this is the identity, so that callers can skip it in hot loops.
    pub fn is_identity(self) -> bool {
        self.0 == Mat3::IDENTITY
    }

    /// The inverse rotation.
    pub fn inverse(self) -> Rotation {
        Rotation(self.0.transpose())
    }

    /// The matrix, for callers that batch their own maths.
    pub fn matrix(self) -> Mat3 {
        self.0
    }

    /// Applies the rotation to a vector.
    pub fn apply(self, v: Vec3) -> Vec3 {
        self.0 * v
    }
}
