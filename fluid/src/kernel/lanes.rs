//! The collision of eqs. 6–7 on a short vector of nodes at once, for the AA kernel's rows.
//!
//! [`Lanes`] is `N` nodes' values of one quantity held side by side; its arithmetic is written
//! lane by lane and inlined into the kernel's `#[target_feature]` functions, where LLVM maps
//! each operation to one AVX-512 instruction or two AVX2 ones.
//!
//! [`collide`] is eqs. 6–7 rearranged for few operations (docs/method.md, "The kernel's form of
//! the collision"): moments from the sums and differences of opposite pairs, the Hermite
//! coefficient A assembled directly from ρuu, P and S, the outputs built pair by pair with the
//! weights folded into the coefficients, fused multiply-adds, and the force terms compiled out
//! when the level has no body force. It is the same map as the plain
//! [`crate::collision::collide`] up to rounding (test below); every instruction set gives the
//! same bits, since an FMA is correctly rounded wherever it runs ([`Real::mul_add`]).
//!
//! It reads the 19 populations straight from the direction arrays and writes the 19 results
//! straight back: the regularized collision needs only ρ, j and Π, so the inputs die after the
//! moments and nothing spills to a staging buffer.

use crate::collision::Relaxation;
use crate::lattice::Q;
use crate::real::{Real, Stored};
use std::ops::{Add, Div, Mul, Sub};

/// `N` nodes' values of one quantity.
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct Lanes<T, const N: usize>([T; N]);

impl<T: Real, const N: usize> Lanes<T, N> {
    /// Every lane `v`.
    #[inline(always)]
    fn splat(v: T) -> Self {
        Lanes([v; N])
    }

    /// `self * a + b` lane by lane, one rounding.
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        let mut r = self.0;
        for ((x, a), b) in r.iter_mut().zip(a.0).zip(b.0) {
            *x = x.mul_add(a, b);
        }
        Lanes(r)
    }

    /// Reads `N` consecutive stored values, widened ([`Stored::load`]).
    ///
    /// # Safety
    /// As [`Stored::load`].
    #[inline(always)]
    unsafe fn load<S: Stored<Compute = T>, const HW: u32>(p: *const S) -> Self {
        // SAFETY: by the contract.
        Lanes(unsafe { S::load::<N, HW>(p) })
    }

    /// Writes the `N` values, rounded to the storage format ([`Stored::store`]).
    ///
    /// # Safety
    /// As [`Stored::store`].
    #[inline(always)]
    unsafe fn store<S: Stored<Compute = T>, const HW: u32>(self, p: *mut S) {
        // SAFETY: by the contract.
        unsafe { S::store::<N, HW>(self.0, p) }
    }
}

macro_rules! lanewise {
    ($tr:ident, $f:ident) => {
        impl<T: Real, const N: usize> $tr for Lanes<T, N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for (a, b) in r.iter_mut().zip(o.0) {
                    *a = $tr::$f(*a, b);
                }
                Lanes(r)
            }
        }
    };
}
lanewise!(Add, add);
lanewise!(Sub, sub);
lanewise!(Mul, mul);
lanewise!(Div, div);

/// The constants of [`collide`] for one level, computed once per call of the kernel.
#[derive(Clone, Copy, Debug)]
pub struct Coefficients<T> {
    /// w1 = 1 + λ.
    shear: T,
    /// 1 − w1, the share of ρuu that survives relaxation.
    keep: T,
    /// ¼(1 − w1) and ¼ w1: the off-diagonal A_ab enters the outputs as ¼ A_ab.
    keep4: T,
    shear4: T,
    /// (w2 − w1)/3 and −w1/3: the isotropic part of A from tr Q and δρ.
    trace: T,
    drho: T,
    /// (1 + w1) F and its eighth: the force term ½(1 + w1)S of A on the diagonal and in ¼ A_ab.
    sforce: [T; 3],
    sforce8: [T; 3],
    /// ½F.
    half_force: [T; 3],
    /// F.
    force: [T; 3],
    /// Whether F ≠ 0 (otherwise the force terms are compiled out).
    pub forced: bool,
}

impl<T: Real> Coefficients<T> {
    /// The constants for relaxation `p`, in the storage precision.
    pub fn new(p: &Relaxation<T>) -> Self {
        let w1 = p.shear.to_f64();
        let w2 = p.bulk.to_f64();
        let f = p.force.map(T::to_f64);
        let t = T::from_f64;
        Coefficients {
            shear: p.shear,
            keep: t(1.0 - w1),
            keep4: t(0.25 * (1.0 - w1)),
            shear4: t(0.25 * w1),
            trace: t((w2 - w1) / 3.0),
            drho: t(-w1 / 3.0),
            sforce: f.map(|v| t((1.0 + w1) * v)),
            sforce8: f.map(|v| t(0.125 * (1.0 + w1) * v)),
            half_force: f.map(|v| t(0.5 * v)),
            force: p.force,
            forced: f != [0.0; 3],
        }
    }
}

/// The 19 quantities of `N` nodes, widened. A plain loop rather than `array::from_fn`, whose
/// closure the compiler may leave out of line, outside the caller's target features: the
/// 16-bit conversions' intrinsics then become calls (4× slower, profiled).
///
/// # Safety
/// For every `q`, `N` values from `base + src[q] + at` must be readable.
#[inline(always)]
unsafe fn load_all<S: Stored, const N: usize, const HW: u32>(
    base: *mut S,
    at: isize,
    src: &[isize; Q],
) -> [Lanes<S::Compute, N>; Q] {
    let mut g = [Lanes::splat(S::Compute::default()); Q];
    for (gq, &s) in g.iter_mut().zip(src) {
        // SAFETY: in bounds by the contract.
        *gq = unsafe { Lanes::load::<S, HW>(base.offset(s + at)) };
    }
    g
}

/// Collides the `N` nodes whose direction-`q` populations start at `base + src[q] + at` and
/// writes the results to `base + dst[q] + at`. `FORCED` must be `p.forced`.
///
/// # Safety
/// For every `q`, `N` values from `base + src[q] + at` must be readable and `N` values from
/// `base + dst[q] + at` writable, and no other thread may touch them during the call. All
/// loads happen before the first store (even AA steps read and write the same slots).
#[inline(always)]
pub unsafe fn collide_lanes<S: Stored, const N: usize, const FORCED: bool, const HW: u32>(
    base: *mut S,
    at: isize,
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Coefficients<S::Compute>,
) {
    // SAFETY: in bounds by the contract.
    let g = unsafe { load_all::<S, N, HW>(base, at, src) };
    let out = collide::<S::Compute, N, FORCED>(&g, p);
    for (o, &d) in out.iter().zip(dst) {
        // SAFETY: in bounds and unshared by the contract.
        unsafe { o.store::<S, HW>(base.offset(d + at)) };
    }
}

/// [`collide_lanes`] where only the lanes with `collides[l]` collide; the others stream their
/// populations unchanged (f_q* = f_q).
///
/// # Safety
/// As [`collide_lanes`].
#[inline(always)]
pub unsafe fn collide_lanes_where<S: Stored, const N: usize, const FORCED: bool, const HW: u32>(
    base: *mut S,
    at: isize,
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Coefficients<S::Compute>,
    collides: [bool; N],
) {
    // SAFETY: in bounds by the contract.
    let g = unsafe { load_all::<S, N, HW>(base, at, src) };
    let out = collide::<S::Compute, N, FORCED>(&g, p);
    for ((o, gq), &d) in out.iter().zip(&g).zip(dst) {
        let mut v = gq.0;
        for ((v, c), &yes) in v.iter_mut().zip(o.0).zip(&collides) {
            if yes {
                *v = c;
            }
        }
        // SAFETY: in bounds and unshared by the contract.
        unsafe { Lanes(v).store::<S, HW>(base.offset(d + at)) };
    }
}

/// Streams `N` nodes without colliding them: f_q* = f_q, written where [`collide_lanes`]
/// writes.
///
/// # Safety
/// As [`collide_lanes`].
#[inline(always)]
pub unsafe fn stream_lanes<S: Stored, const N: usize>(
    base: *mut S,
    at: isize,
    src: &[isize; Q],
    dst: &[isize; Q],
) {
    // The stored values move as they are: no widening, so every format keeps its bits.
    // SAFETY: in bounds by the contract; all loads before the first store.
    let g: [[S; N]; Q] = std::array::from_fn(|q| unsafe {
        std::ptr::read_unaligned(base.offset(src[q] + at).cast::<[S; N]>())
    });
    for (o, &d) in g.iter().zip(dst) {
        // SAFETY: in bounds and unshared by the contract.
        unsafe { std::ptr::write_unaligned(base.offset(d + at).cast::<[S; N]>(), *o) };
    }
}

/// Eqs. 6–7 (with the Guo force of [`crate::collision`]) on `N` nodes, in the rearranged form
/// of docs/method.md, "The kernel's form of the collision".
#[inline(always)]
fn collide<T: Real, const N: usize, const FORCED: bool>(
    g: &[Lanes<T, N>; Q],
    p: &Coefficients<T>,
) -> [Lanes<T, N>; Q] {
    let c = |v: f64| Lanes::<T, N>::splat(T::from_f64(v));
    let s = Lanes::<T, N>::splat;
    // Sums and differences of the opposite pairs (1,2), (3,4), …, (17,18).
    let sum = |i: usize| g[i] + g[i + 1];
    let dif = |i: usize| g[i] - g[i + 1];
    let (s1, s3, s5, s7, s9) = (sum(1), sum(3), sum(5), sum(7), sum(9));
    let (s11, s13, s15, s17) = (sum(11), sum(13), sum(15), sum(17));
    let (d1, d3, d5, d7, d9) = (dif(1), dif(3), dif(5), dif(7), dif(9));
    let (d11, d13, d15, d17) = (dif(11), dif(13), dif(15), dif(17));
    // δρ, j and the second moments P = Σ g_i c_i c_i of the deviations.
    let e_xy = s7 + s9;
    let e_xz = s11 + s13;
    let e_yz = s15 + s17;
    let drho = g[0] + s1 + s3 + s5 + e_xy + e_xz + e_yz;
    let jx = d1 + d7 + d9 + d11 + d13;
    let jy = d3 + d7 - d9 + d15 + d17;
    let jz = d5 + d11 - d13 + d15 - d17;
    let pxx = s1 + e_xy + e_xz;
    let pyy = s3 + e_xy + e_yz;
    let pzz = s5 + e_xz + e_yz;
    let pxy = s7 - s9;
    let pxz = s11 - s13;
    let pyz = s15 - s17;

    let one = c(1.0);
    let rho = one + drho;
    let inv = one / rho;
    // ρu = j + F/2 and the post-collision momentum j* = ρu + F/2 = j + F.
    let (rux, ruy, ruz, jsx, jsy, jsz) = if FORCED {
        let [hx, hy, hz] = p.half_force.map(s);
        let [fx, fy, fz] = p.force.map(s);
        (jx + hx, jy + hy, jz + hz, jx + fx, jy + fy, jz + fz)
    } else {
        (jx, jy, jz, jx, jy, jz)
    };
    let ux = rux * inv;
    let uy = ruy * inv;
    let uz = ruz * inv;
    let ruxx = rux * ux;
    let ruyy = ruy * uy;
    let ruzz = ruz * uz;
    // tr Q = tr P − δρ − ρu² + u·F, and the isotropic part of A.
    let mut trq = (pxx + pyy + pzz) - drho - (ruxx + ruyy + ruzz);
    if FORCED {
        let [fx, fy, fz] = p.force.map(s);
        trq = trq + ux.mul_add(fx, uy.mul_add(fy, uz * fz));
    }
    let iso = s(p.trace).mul_add(trq, s(p.drho) * drho);
    // A = (1 − w1) ρuu + w1 P + ½(1 + w1) S + iso I; the off-diagonals as ¼ A_ab.
    let (keep, shear) = (s(p.keep), s(p.shear));
    let (keep4, shear4) = (s(p.keep4), s(p.shear4));
    let (mut axx, mut ayy, mut azz) = (iso, iso, iso);
    let (mut hxy, mut hxz, mut hyz) = (shear4 * pxy, shear4 * pxz, shear4 * pyz);
    if FORCED {
        let [gx, gy, gz] = p.sforce.map(s);
        axx = gx.mul_add(ux, axx);
        ayy = gy.mul_add(uy, ayy);
        azz = gz.mul_add(uz, azz);
        let [ex, ey, ez] = p.sforce8.map(s);
        hxy = ey.mul_add(ux, ex.mul_add(uy, hxy));
        hxz = ez.mul_add(ux, ex.mul_add(uz, hxz));
        hyz = ez.mul_add(uy, ey.mul_add(uz, hyz));
    }
    let axx = keep.mul_add(ruxx, shear.mul_add(pxx, axx));
    let ayy = keep.mul_add(ruyy, shear.mul_add(pyy, ayy));
    let azz = keep.mul_add(ruzz, shear.mul_add(pzz, azz));
    let hxy = keep4.mul_add(rux * uy, hxy);
    let hxz = keep4.mul_add(rux * uz, hxz);
    let hyz = keep4.mul_add(ruy * uz, hyz);
    // Eq. 6: f_i* = a_i [δρ − 1.5 tr A + 4.5 A:c_i c_i + 3 c_i·j*], pair by pair.
    let base = c(-1.5).mul_add(axx + ayy + azz, drho);
    let b18 = base * c(1.0 / 18.0);
    let b36 = base * c(1.0 / 36.0);
    let (j6x, j6y, j6z) = (jsx * c(1.0 / 6.0), jsy * c(1.0 / 6.0), jsz * c(1.0 / 6.0));
    let (j12x, j12y, j12z) = (
        jsx * c(1.0 / 12.0),
        jsy * c(1.0 / 12.0),
        jsz * c(1.0 / 12.0),
    );
    let quarter = c(0.25);
    let eighth = c(0.125);
    let bx = quarter.mul_add(axx, b18);
    let by = quarter.mul_add(ayy, b18);
    let bz = quarter.mul_add(azz, b18);
    let pxy_ = eighth.mul_add(axx + ayy, b36);
    let pxz_ = eighth.mul_add(axx + azz, b36);
    let pyz_ = eighth.mul_add(ayy + azz, b36);
    let (xy_p, xy_m) = (pxy_ + hxy, pxy_ - hxy);
    let (xz_p, xz_m) = (pxz_ + hxz, pxz_ - hxz);
    let (yz_p, yz_m) = (pyz_ + hyz, pyz_ - hyz);
    let (jxy_p, jxy_m) = (j12x + j12y, j12x - j12y);
    let (jxz_p, jxz_m) = (j12x + j12z, j12x - j12z);
    let (jyz_p, jyz_m) = (j12y + j12z, j12y - j12z);
    [
        base * c(1.0 / 3.0),
        bx + j6x,
        bx - j6x,
        by + j6y,
        by - j6y,
        bz + j6z,
        bz - j6z,
        xy_p + jxy_p,
        xy_p - jxy_p,
        xy_m + jxy_m,
        xy_m - jxy_m,
        xz_p + jxz_p,
        xz_p - jxz_p,
        xz_m + jxz_m,
        xz_m - jxz_m,
        yz_p + jyz_p,
        yz_p - jyz_p,
        yz_m + jyz_m,
        yz_m - jyz_m,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision;

    /// The rearranged collision is the plain one of crate::collision up to rounding, with and
    /// without a body force, for general w1 and w2, on populations of the size the solver sees
    /// (deviations up to 0.05, |u| up to ~0.2).
    #[test]
    fn rearranged_collision_equals_the_plain_one_to_rounding() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (shear, bulk, force) in [
            (-0.97, 0.0, [0.0; 3]),
            (-0.6, 0.0, [2e-4, -1e-4, 5e-5]),
            (0.3, 0.4, [0.0, 0.0, 1e-3]),
        ] {
            let relax = Relaxation::<f64> { shear, bulk, force };
            let k = Coefficients::new(&relax);
            assert_eq!(k.forced, force != [0.0; 3]);
            for _ in 0..200 {
                let g: [f64; Q] = std::array::from_fn(|_| 0.1 * next());
                let want = collision::collide(&g, &relax);
                let lanes = g.map(|v| Lanes::<f64, 1>([v]));
                let got = if k.forced {
                    collide::<f64, 1, true>(&lanes, &k)
                } else {
                    collide::<f64, 1, false>(&lanes, &k)
                };
                for q in 0..Q {
                    // Both round ~60 operations on O(0.1) values: a few 1e-16 each.
                    let d = (got[q].0[0] - want[q]).abs();
                    assert!(d < 1e-14, "q = {q}: {} vs {}", got[q].0[0], want[q]);
                }
            }
        }
    }
}
