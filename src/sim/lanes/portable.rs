//! Four lanes as plain arrays ([`F4`], [`M4`], [`V4`]): every operation lane by lane, which LLVM
//! turns into two 128-bit instructions on SSE2, NEON or wasm simd128, and into one 256-bit one
//! inside a function compiled for AVX2.

use super::{Lane, LaneVec, Wide};
use crate::math::{Real, Vec3};
use std::ops::{Add, BitAnd, Div, Mul, Neg, Not, Sub};

/// Four `f64` lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct F4(pub [Real; 4]);

/// Four truth values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct M4(pub [bool; 4]);

macro_rules! lanewise {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a.0, $b.0);
        let f = |$x: Real, $y: Real| $e;
        [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
    }};
}

macro_rules! f4_op {
    ($tr:ident, $m:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $m(self, o: F4) -> F4 {
                F4(lanewise!(self, o, |x, y| x $op y))
            }
        }
    };
}
f4_op!(Add, add, +);
f4_op!(Sub, sub, -);
f4_op!(Mul, mul, *);
f4_op!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        let a = self.0;
        F4([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] & b[0], a[1] & b[1], a[2] & b[2], a[3] & b[3]])
    }
}

impl Not for M4 {
    type Output = M4;
    #[inline(always)]
    fn not(self) -> M4 {
        let a = self.0;
        M4([!a[0], !a[1], !a[2], !a[3]])
    }
}

impl Lane for F4 {
    type Mask = M4;
    type V = V4;
    #[inline(always)]
    fn splat(x: Real) -> Self {
        F4([x; 4])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let a = self.0;
        F4([a[0].sqrt(), a[1].sqrt(), a[2].sqrt(), a[3].sqrt()])
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M4 {
        let (a, b) = (self.0, o.0);
        M4([a[0] < b[0], a[1] < b[1], a[2] < b[2], a[3] < b[3]])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M4 {
        o.lt(self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F4(lanewise!(self, o, |x, y| if y < x { y } else { x }))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F4(lanewise!(self, o, |x, y| if y > x { y } else { x }))
    }
    #[inline(always)]
    fn select(m: M4, a: Self, b: Self) -> Self {
        let (m, a, b) = (m.0, a.0, b.0);
        F4([if m[0] { a[0] } else { b[0] }, if m[1] { a[1] } else { b[1] }, if m[2] { a[2] } else { b[2] }, if m[3] { a[3] } else { b[3] }])
    }
    #[inline(always)]
    fn any(m: M4) -> bool {
        let m = m.0;
        (m[0] | m[1]) | (m[2] | m[3])
    }
    #[inline(always)]
    fn all(m: M4) -> bool {
        let m = m.0;
        (m[0] & m[1]) & (m[2] & m[3])
    }
    #[inline(always)]
    fn mask(b: bool) -> M4 {
        M4([b; 4])
    }
}

impl Wide for F4 {
    #[inline(always)]
    fn from_array(a: [Real; 4]) -> Self {
        F4(a)
    }
    #[inline(always)]
    fn to_array(self) -> [Real; 4] {
        self.0
    }
    #[inline(always)]
    fn vec_from(v: [Vec3; 4]) -> V4 {
        V4 { x: F4([v[0].x, v[1].x, v[2].x, v[3].x]), y: F4([v[0].y, v[1].y, v[2].y, v[3].y]), z: F4([v[0].z, v[1].z, v[2].z, v[3].z]) }
    }
    #[inline(always)]
    fn vec_components(v: V4) -> [F4; 3] {
        [v.x, v.y, v.z]
    }
    #[inline(always)]
    fn vec_of(x: F4, y: F4, z: F4) -> V4 {
        V4 { x, y, z }
    }
    #[inline(always)]
    fn vec_to(v: V4) -> [Vec3; 4] {
        std::array::from_fn(|l| v.get(l))
    }
    #[inline(always)]
    fn bits(m: M4) -> u32 {
        let m = m.0;
        (m[0] as u32) | (m[1] as u32) << 1 | (m[2] as u32) << 2 | (m[3] as u32) << 3
    }
    #[inline(always)]
    fn mask_from(m: [bool; 4]) -> M4 {
        M4(m)
    }
}

/// Four 3-vectors, one per lane, stored by component.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V4 {
    /// x components (lane l is vector l's).
    pub x: F4,
    /// y components.
    pub y: F4,
    /// z components.
    pub z: F4,
}

impl V4 {
    /// Lane `l` as a `Vec3`.
    #[inline(always)]
    pub fn get(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
}

lane_vec!(V4, F4, M4);
