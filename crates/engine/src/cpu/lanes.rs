//! Arithmetic on [`LANES`] doubles at once, for the pair pass's lanes (`pair_lanes`).
//!
//! Each operation is the scalar operation of [`Vec3`] applied lane by lane, in the same order and with the
//! same rounding (no fused multiply-add: Rust never contracts `a * b + c`), so a pair evaluated in a lane
//! gets the bits it gets alone. The types are plain arrays that the compiler turns into vector
//! instructions (checked with `perf annotate` in docs/benchmarks.md): every function here is
//! `inline(always)`, so that it is compiled with the target features of the kernel that calls it.

use crate::vec3::{Real, Vec3};
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Pairs evaluated at once: four doubles fill one AVX2 register.
pub(super) const LANES: usize = 4;

/// One double per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct F(pub [Real; LANES]);

/// One condition per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct M(pub [bool; LANES]);

/// One 3-vector per lane, as three lanes of components.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct V {
    pub x: F,
    pub y: F,
    pub z: F,
}

macro_rules! lanewise {
    ($($trait:ident $f:ident $op:tt),*) => {$(
        impl $trait for F {
            type Output = F;
            #[inline(always)]
            fn $f(self, o: F) -> F {
                F(std::array::from_fn(|k| self.0[k] $op o.0[k]))
            }
        }
        impl $trait for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: V) -> V {
                V { x: self.x $op o.x, y: self.y $op o.y, z: self.z $op o.z }
            }
        }
        impl $trait<F> for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, s: F) -> V {
                V { x: self.x $op s, y: self.y $op s, z: self.z $op s }
            }
        }
    )*};
}
lanewise!(Add add +, Sub sub -, Mul mul *, Div div /);

impl Neg for F {
    type Output = F;
    #[inline(always)]
    fn neg(self) -> F {
        F(self.0.map(|a| -a))
    }
}
impl Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        V { x: -self.x, y: -self.y, z: -self.z }
    }
}

impl F {
    #[inline(always)]
    pub fn splat(a: Real) -> F {
        F([a; LANES])
    }
    #[inline(always)]
    pub fn sqrt(self) -> F {
        F(self.0.map(Real::sqrt))
    }
    #[inline(always)]
    pub fn abs(self) -> F {
        F(self.0.map(Real::abs))
    }
    #[inline(always)]
    pub fn lt(self, o: F) -> M {
        M(std::array::from_fn(|k| self.0[k] < o.0[k]))
    }
    #[inline(always)]
    pub fn gt(self, o: F) -> M {
        M(std::array::from_fn(|k| self.0[k] > o.0[k]))
    }
    #[inline(always)]
    pub fn ge(self, o: F) -> M {
        M(std::array::from_fn(|k| self.0[k] >= o.0[k]))
    }
    /// `Real::clamp` lane by lane (a NaN stays NaN).
    #[inline(always)]
    pub fn clamp(self, lo: F, hi: F) -> F {
        F(std::array::from_fn(|k| {
            let x = self.0[k];
            if x < lo.0[k] {
                lo.0[k]
            } else if x > hi.0[k] {
                hi.0[k]
            } else {
                x
            }
        }))
    }
}

impl M {
    #[inline(always)]
    pub fn or(self, o: M) -> M {
        M(std::array::from_fn(|k| self.0[k] | o.0[k]))
    }
    #[inline(always)]
    pub fn and(self, o: M) -> M {
        M(std::array::from_fn(|k| self.0[k] & o.0[k]))
    }
    #[inline(always)]
    pub fn not(self) -> M {
        M(self.0.map(|a| !a))
    }
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().any(|&a| a)
    }
    /// `a` where the lane's condition holds, else `b`.
    #[inline(always)]
    pub fn select(self, a: F, b: F) -> F {
        F(std::array::from_fn(|k| if self.0[k] { a.0[k] } else { b.0[k] }))
    }
    #[inline(always)]
    pub fn select_v(self, a: V, b: V) -> V {
        V { x: self.select(a.x, b.x), y: self.select(a.y, b.y), z: self.select(a.z, b.z) }
    }
}

impl V {
    #[inline(always)]
    pub fn splat(v: Vec3) -> V {
        V { x: F::splat(v.x), y: F::splat(v.y), z: F::splat(v.z) }
    }
    /// The lanes of `f(k)` for each lane `k`.
    #[inline(always)]
    pub fn gather(f: impl Fn(usize) -> Vec3) -> V {
        let mut v = V::default();
        for k in 0..LANES {
            let a = f(k);
            (v.x.0[k], v.y.0[k], v.z.0[k]) = (a.x, a.y, a.z);
        }
        v
    }
    #[inline(always)]
    pub fn lane(&self, k: usize) -> Vec3 {
        Vec3::new(self.x.0[k], self.y.0[k], self.z.0[k])
    }
    /// [`Vec3::dot`]: `(x x' + y y') + z z'`.
    #[inline(always)]
    pub fn dot(self, o: V) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// [`Vec3::cross`].
    #[inline(always)]
    pub fn cross(self, o: V) -> V {
        V { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
    #[inline(always)]
    pub fn norm2(self) -> F {
        self.dot(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane operations give the scalar bits, signed zeros included.
    #[test]
    fn lanes_compute_what_vec3_computes_lane_by_lane() {
        let a = [Vec3::new(0.3, -1.7, 2.5e-9), Vec3::new(-0.0, 0.0, 1e300), Vec3::new(1.0 / 3.0, 7.0, -2.0), Vec3::new(5.5, -0.25, 3.0)];
        let b = [Vec3::new(1.1, 0.9, -4.0), Vec3::new(2.0, -0.5, 1e10), Vec3::new(-1.0, 0.5, 0.125), Vec3::new(0.0, 0.0, 0.0)];
        let (va, vb) = (V::gather(|k| a[k]), V::gather(|k| b[k]));
        let (dot, cross, sum, quot) = (va.dot(vb), va.cross(vb), va + vb * va.x, va / vb.y);
        let clamped = va.x.clamp(F::splat(-0.5), F::splat(0.5));
        for k in 0..LANES {
            assert_eq!(dot.0[k].to_bits(), a[k].dot(b[k]).to_bits(), "lane {k}");
            let c = a[k].cross(b[k]);
            assert_eq!([cross.lane(k).x, cross.lane(k).y, cross.lane(k).z].map(Real::to_bits), [c.x, c.y, c.z].map(Real::to_bits));
            let s = a[k] + b[k] * a[k].x;
            assert_eq!(sum.lane(k), s);
            let q = a[k] / b[k].y;
            assert_eq!([quot.lane(k).x, quot.lane(k).y].map(Real::to_bits), [q.x, q.y].map(Real::to_bits));
            assert_eq!(clamped.0[k].to_bits(), a[k].x.clamp(-0.5, 0.5).to_bits());
        }
        assert_eq!(F::splat(4.0).sqrt(), F::splat(2.0));
        assert_eq!(va.y.lt(F::splat(0.0)), M([true, false, false, true]));
        assert_eq!(M([true, false, true, false]).select(F::splat(1.0), F::splat(2.0)), F([1.0, 2.0, 1.0, 2.0]));
    }
}
