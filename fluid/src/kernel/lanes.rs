//! The collision of eqs. 6–7 on a short vector of nodes at once, for the AA kernel's rows.
//!
//! [`Lanes`] is `N` nodes' values of one quantity held side by side; its arithmetic is written
//! lane by lane and inlined into the kernel's `#[target_feature]` functions, where LLVM maps
//! each operation to one AVX-512 or AVX2 instruction. [`collide`] performs exactly the
//! operations of [`crate::collision::collide`], in the same order and without fused
//! multiply-adds, so each lane is bit for bit the scalar collision (the kernel tests hold the
//! two together through the reference kernel).
//!
//! It reads the 19 populations straight from the direction arrays and writes the 19 results
//! straight back: the regularized collision needs only ρ, j and Π, so the inputs die after the
//! moments and nothing spills to a staging buffer.

use crate::collision::Relaxation;
use crate::lattice::Q;
use crate::real::Real;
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

    /// Reads `N` consecutive values.
    ///
    /// # Safety
    /// `p .. p + N` must be readable.
    #[inline(always)]
    unsafe fn load(p: *const T) -> Self {
        // SAFETY: by the contract; no alignment is assumed.
        Lanes(unsafe { std::ptr::read_unaligned(p.cast::<[T; N]>()) })
    }

    /// Writes `N` consecutive values.
    ///
    /// # Safety
    /// `p .. p + N` must be writable and not aliased by a live reference.
    #[inline(always)]
    unsafe fn store(self, p: *mut T) {
        // SAFETY: by the contract; no alignment is assumed.
        unsafe { std::ptr::write_unaligned(p.cast::<[T; N]>(), self.0) }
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

/// Collides the `N` nodes whose direction-`q` populations start at `base + src[q] + at` and
/// writes the results to `base + dst[q] + at`.
///
/// # Safety
/// For every `q`, `N` values from `base + src[q] + at` must be readable and `N` values from
/// `base + dst[q] + at` writable, and no other thread may touch them during the call. All
/// loads happen before the first store (even AA steps read and write the same slots).
#[inline(always)]
pub unsafe fn collide_lanes<T: Real, const N: usize>(
    base: *mut T,
    at: isize,
    src: &[isize; Q],
    dst: &[isize; Q],
    p: &Relaxation<T>,
) {
    // SAFETY: in bounds by the contract.
    let g: [Lanes<T, N>; Q] =
        std::array::from_fn(|q| unsafe { Lanes::load(base.offset(src[q] + at)) });
    let out = collide(&g, p);
    for (o, &d) in out.iter().zip(dst) {
        // SAFETY: in bounds and unshared by the contract.
        unsafe { o.store(base.offset(d + at)) };
    }
}

/// [`crate::collision::collide`] on `N` nodes; see there for the equations (6–7, Guo force).
/// Keep the two in step: same operations, same order.
#[inline(always)]
fn collide<T: Real, const N: usize>(g: &[Lanes<T, N>; Q], p: &Relaxation<T>) -> [Lanes<T, N>; Q] {
    let c = |v: f64| Lanes::<T, N>::splat(T::from_f64(v));
    let one = c(1.0);
    let half = c(0.5);
    let third = c(1.0 / 3.0);
    let drho = g[0]
        + g[1]
        + g[2]
        + g[3]
        + g[4]
        + g[5]
        + g[6]
        + g[7]
        + g[8]
        + g[9]
        + g[10]
        + g[11]
        + g[12]
        + g[13]
        + g[14]
        + g[15]
        + g[16]
        + g[17]
        + g[18];
    let jx = g[1] - g[2] + g[7] - g[8] + g[9] - g[10] + g[11] - g[12] + g[13] - g[14];
    let jy = g[3] - g[4] + g[7] - g[8] - g[9] + g[10] + g[15] - g[16] + g[17] - g[18];
    let jz = g[5] - g[6] + g[11] - g[12] - g[13] + g[14] + g[15] - g[16] - g[17] + g[18];
    let d_xy = g[7] + g[8] + g[9] + g[10];
    let d_xz = g[11] + g[12] + g[13] + g[14];
    let d_yz = g[15] + g[16] + g[17] + g[18];
    let pxx = g[1] + g[2] + d_xy + d_xz;
    let pyy = g[3] + g[4] + d_xy + d_yz;
    let pzz = g[5] + g[6] + d_xz + d_yz;
    let pxy = g[7] + g[8] - g[9] - g[10];
    let pxz = g[11] + g[12] - g[13] - g[14];
    let pyz = g[15] + g[16] - g[17] - g[18];

    let rho = one + drho;
    let inv = one / rho;
    let [fx, fy, fz] = p.force.map(Lanes::splat);
    let ux = (jx + half * fx) * inv;
    let uy = (jy + half * fy) * inv;
    let uz = (jz + half * fz) * inv;
    let ruxx = rho * ux * ux;
    let ruyy = rho * uy * uy;
    let ruzz = rho * uz * uz;
    let ruxy = rho * ux * uy;
    let ruxz = rho * ux * uz;
    let ruyz = rho * uy * uz;
    let sxx = ux * fx + ux * fx;
    let syy = uy * fy + uy * fy;
    let szz = uz * fz + uz * fz;
    let sxy = ux * fy + uy * fx;
    let sxz = ux * fz + uz * fx;
    let syz = uy * fz + uz * fy;
    let cd = drho * third;
    let qxx = pxx - cd - ruxx + half * sxx;
    let qyy = pyy - cd - ruyy + half * syy;
    let qzz = pzz - cd - ruzz + half * szz;
    let qxy = pxy - ruxy + half * sxy;
    let qxz = pxz - ruxz + half * sxz;
    let qyz = pyz - ruyz + half * syz;
    let tr3 = (qxx + qyy + qzz) * third;
    let (w1, w2) = (Lanes::splat(p.shear), Lanes::splat(p.bulk));
    let iso = w2 * tr3 - w1 * tr3;
    let axx = ruxx + w1 * qxx + iso + half * sxx;
    let ayy = ruyy + w1 * qyy + iso + half * syy;
    let azz = ruzz + w1 * qzz + iso + half * szz;
    let axy = ruxy + w1 * qxy + half * sxy;
    let axz = ruxz + w1 * qxz + half * sxz;
    let ayz = ruyz + w1 * qyz + half * syz;
    let three = c(3.0);
    let jxs = three * (rho * ux + half * fx);
    let jys = three * (rho * uy + half * fy);
    let jzs = three * (rho * uz + half * fz);
    let k = c(4.5);
    let base = drho - c(1.5) * (axx + ayy + azz);
    let w0 = c(1.0 / 3.0);
    let w1s = c(1.0 / 18.0);
    let w2s = c(1.0 / 36.0);
    let bx = base + k * axx;
    let by = base + k * ayy;
    let bz = base + k * azz;
    let bxy = base + k * (axx + ayy);
    let bxz = base + k * (axx + azz);
    let byz = base + k * (ayy + azz);
    let kxy = k * (axy + axy);
    let kxz = k * (axz + axz);
    let kyz = k * (ayz + ayz);
    [
        w0 * base,
        w1s * (bx + jxs),
        w1s * (bx - jxs),
        w1s * (by + jys),
        w1s * (by - jys),
        w1s * (bz + jzs),
        w1s * (bz - jzs),
        w2s * (bxy + kxy + jxs + jys),
        w2s * (bxy + kxy - jxs - jys),
        w2s * (bxy - kxy + jxs - jys),
        w2s * (bxy - kxy - jxs + jys),
        w2s * (bxz + kxz + jxs + jzs),
        w2s * (bxz + kxz - jxs - jzs),
        w2s * (bxz - kxz + jxs - jzs),
        w2s * (bxz - kxz - jxs + jzs),
        w2s * (byz + kyz + jys + jzs),
        w2s * (byz + kyz - jys - jzs),
        w2s * (byz - kyz + jys - jzs),
        w2s * (byz - kyz - jys + jzs),
    ]
}
