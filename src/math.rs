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
