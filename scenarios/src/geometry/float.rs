//! The float types the geometry kernels run in: f32 (the case frame, what parry2d computes in)
//! and f64 (world coordinates, as WOMD stores them).
//!
//! Every kernel is written once, generic over [`Real`], and monomorphised per type: each caller
//! keeps its own precision and the exact order of its arithmetic (Rust never fuses or reorders
//! float operations), so moving a kernel here changes no result.

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// f32 or f64: the arithmetic the kernels use, each method the type's own.
pub trait Real:
    Copy
    + PartialOrd
    + Debug
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// +infinity.
    const INFINITY: Self;
    /// -infinity.
    const NEG_INFINITY: Self;

    /// `|x|`.
    fn abs(self) -> Self;
    /// `sqrt(x)`.
    fn sqrt(self) -> Self;
    /// `sqrt(x^2 + y^2)` without undue overflow or underflow (the type's `hypot`).
    fn hypot(self, y: Self) -> Self;
    /// The smaller of two (the other one when one is NaN).
    fn min(self, other: Self) -> Self;
    /// The larger of two (the other one when one is NaN).
    fn max(self, other: Self) -> Self;
    /// `x` within `[lo, hi]` (NaN stays NaN).
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// `cos(x)`, x in rad.
    fn cos(self) -> Self;
    /// `sin(x)`, x in rad.
    fn sin(self) -> Self;
    /// The nearest f32 (parry2d computes in f32).
    fn to_f32(self) -> f32;
    /// From an f32, exactly.
    fn from_f32(x: f32) -> Self;
    /// The origin parry2d's f32 queries of two boxes are placed around, given the first box's
    /// centre: none for f32 (the case frame, near the origin: the boxes go to parry2d as they
    /// are); the first box's centre for f64 (world coordinates, thousands of metres out, where
    /// f32 would round to a millimetre: around the first box, f32 rounds at box scale).
    fn parry_origin(first_centre_m: [Self; 2]) -> [Self; 2];
}

macro_rules! real {
    ($t:ty, $origin:expr) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const INFINITY: Self = <$t>::INFINITY;
            const NEG_INFINITY: Self = <$t>::NEG_INFINITY;

            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn hypot(self, y: Self) -> Self {
                <$t>::hypot(self, y)
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
            #[inline]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline]
            fn clamp(self, lo: Self, hi: Self) -> Self {
                <$t>::clamp(self, lo, hi)
            }
            #[inline]
            fn cos(self) -> Self {
                <$t>::cos(self)
            }
            #[inline]
            fn sin(self) -> Self {
                <$t>::sin(self)
            }
            #[inline]
            fn to_f32(self) -> f32 {
                self as f32
            }
            #[inline]
            fn from_f32(x: f32) -> Self {
                Self::from(x)
            }
            #[inline]
            fn parry_origin(first_centre_m: [Self; 2]) -> [Self; 2] {
                let origin: fn([Self; 2]) -> [Self; 2] = $origin;
                origin(first_centre_m)
            }
        }
    };
}

real!(f32, |_| [0.0; 2]);
real!(f64, |first_centre_m| first_centre_m);
