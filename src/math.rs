//! Scalar and vector types, and the few elementary functions the core uses.
//!
//! Physics is `f64` throughout. Transcendental functions come from the `libm` crate so that the
//! native and WebAssembly builds compute bit-identical results (glibc and Rust's wasm libm differ
//! in the last bits of `ln`, `exp`, `pow`). Square roots are exact in IEEE 754 and are taken from
//! the standard library; δ^{3/2} is always written `δ * δ.sqrt()`.

/// Real numbers of the physics (SI units).
pub type Real = f64;
/// A 3-vector of the physics (metres, m/s, N, …); y is vertical, gravity points along −y.
pub type Vec3 = glam::DVec3;

/// Natural logarithm, identical on every target.
#[inline]
pub fn ln(x: Real) -> Real {
    libm::log(x)
}
/// Exponential, identical on every target.
#[inline]
pub fn exp(x: Real) -> Real {
    libm::exp(x)
}
/// x^y, identical on every target.
#[inline]
pub fn pow(x: Real, y: Real) -> Real {
    libm::pow(x, y)
}
/// Sine, identical on every target.
#[inline]
pub fn sin(x: Real) -> Real {
    libm::sin(x)
}
/// Cosine, identical on every target.
#[inline]
pub fn cos(x: Real) -> Real {
    libm::cos(x)
}
/// Arc tangent of y/x, identical on every target.
#[inline]
pub fn atan2(y: Real, x: Real) -> Real {
    libm::atan2(y, x)
}
/// Tangent, identical on every target.
#[inline]
pub fn tan(x: Real) -> Real {
    libm::tan(x)
}

/// Volume (4/3) π r³ of a sphere of radius `r` (m³).
#[inline]
pub fn sphere_volume(r: Real) -> Real {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Mass ρ (4/3) π r³ of a sphere of density `density` (kg/m³) and radius `r` (m), in kg: the one
/// expression every mass in grainlab is computed by (the same bits wherever it is needed).
#[inline]
pub fn sphere_mass(density: Real, r: Real) -> Real {
    density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Relative difference |a − b| / |b| (or |a − b| when b = 0).
pub fn rel_err(a: Real, b: Real) -> Real {
    if b == 0.0 { (a - b).abs() } else { ((a - b) / b).abs() }
}

/// 64-bit hash of a sequence of reals, by their bit patterns (FNV-1a); used by golden-hash tests.
pub fn hash_reals<I: IntoIterator<Item = Real>>(values: I) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// A [`Vec3`] padded to 32 bytes and aligned to them: x, y, z and a fourth lane that stays +0.
/// One 256-bit register loads or stores it whole, which is why the force and torque sums are kept
/// in it (the pair pass adds each contact's force to both grains four lanes at a time). It reads
/// as the `Vec3` it holds (`Deref`); `+=` and `-=` take a `Vec3`, component by component, as on a
/// `Vec3`, so the sums are the same bits.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub struct Vec3A {
    v: Vec3,
    /// Always +0.0 (no operation writes another value), so lane-wise adds of whole rows keep it +0.
    pad: Real,
}

impl Vec3A {
    /// The zero vector.
    pub const ZERO: Vec3A = Vec3A { v: Vec3::ZERO, pad: 0.0 };
    /// The padded copy of `v`.
    #[inline(always)]
    pub const fn new(v: Vec3) -> Vec3A {
        Vec3A { v, pad: 0.0 }
    }
    /// The vector held.
    #[inline(always)]
    pub const fn get(self) -> Vec3 {
        self.v
    }
}

impl From<Vec3> for Vec3A {
    #[inline(always)]
    fn from(v: Vec3) -> Vec3A {
        Vec3A::new(v)
    }
}

impl From<Vec3A> for Vec3 {
    #[inline(always)]
    fn from(v: Vec3A) -> Vec3 {
        v.v
    }
}

impl std::ops::Deref for Vec3A {
    type Target = Vec3;
    #[inline(always)]
    fn deref(&self) -> &Vec3 {
        &self.v
    }
}

impl std::ops::DerefMut for Vec3A {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut Vec3 {
        &mut self.v
    }
}

impl std::ops::AddAssign<Vec3> for Vec3A {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec3) {
        self.v += o;
    }
}

impl std::ops::SubAssign<Vec3> for Vec3A {
    #[inline(always)]
    fn sub_assign(&mut self, o: Vec3) {
        self.v -= o;
    }
}

/// Equal when the vectors are (the padding is always +0).
impl PartialEq for Vec3A {
    #[inline]
    fn eq(&self, o: &Vec3A) -> bool {
        self.v == o.v
    }
}
