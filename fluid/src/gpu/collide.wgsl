// The collision of docs/method.md eqs. 6–7 with the Guo-type body force, on deviations
// g_i = f_i − a_i (ρ0 = 1): the arithmetic of fluid/src/collision.rs `collide`, line for line.

struct Params {
    nx: u32,
    ny: u32,
    nz: u32,
    n: u32,
    // 1 + λ (eq. 8) and 1 + λ_ν (eq. 9).
    shear: f32,
    bulk: f32,
    fx: f32,
    fy: f32,
    fz: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

fn collide(g: array<f32, 19>) -> array<f32, 19> {
    let drho = g[0] + g[1] + g[2] + g[3] + g[4] + g[5] + g[6] + g[7] + g[8] + g[9] + g[10]
        + g[11] + g[12] + g[13] + g[14] + g[15] + g[16] + g[17] + g[18];
    let jx = g[1] - g[2] + g[7] - g[8] + g[9] - g[10] + g[11] - g[12] + g[13] - g[14];
    let jy = g[3] - g[4] + g[7] - g[8] - g[9] + g[10] + g[15] - g[16] + g[17] - g[18];
    let jz = g[5] - g[6] + g[11] - g[12] - g[13] + g[14] + g[15] - g[16] - g[17] + g[18];
    // Second moments of the deviations.
    let d_xy = g[7] + g[8] + g[9] + g[10];
    let d_xz = g[11] + g[12] + g[13] + g[14];
    let d_yz = g[15] + g[16] + g[17] + g[18];
    let pxx = g[1] + g[2] + d_xy + d_xz;
    let pyy = g[3] + g[4] + d_xy + d_yz;
    let pzz = g[5] + g[6] + d_xz + d_yz;
    let pxy = g[7] + g[8] - g[9] - g[10];
    let pxz = g[11] + g[12] - g[13] - g[14];
    let pyz = g[15] + g[16] - g[17] - g[18];

    let rho = 1.0 + drho;
    let inv = 1.0 / rho;
    let fx = p.fx;
    let fy = p.fy;
    let fz = p.fz;
    let ux = (jx + 0.5 * fx) * inv;
    let uy = (jy + 0.5 * fy) * inv;
    let uz = (jz + 0.5 * fz) * inv;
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
    // Q = Π − Π_eq + S/2.
    let cd = drho * (1.0 / 3.0);
    let qxx = pxx - cd - ruxx + 0.5 * sxx;
    let qyy = pyy - cd - ruyy + 0.5 * syy;
    let qzz = pzz - cd - ruzz + 0.5 * szz;
    let qxy = pxy - ruxy + 0.5 * sxy;
    let qxz = pxz - ruxz + 0.5 * sxz;
    let qyz = pyz - ruyz + 0.5 * syz;
    // Eq. 7: the traceless part relaxed by 1 + λ, the trace by 1 + λ_ν.
    let tr3 = (qxx + qyy + qzz) * (1.0 / 3.0);
    let w1 = p.shear;
    let iso = p.bulk * tr3 - w1 * tr3;
    let axx = ruxx + w1 * qxx + iso + 0.5 * sxx;
    let ayy = ruyy + w1 * qyy + iso + 0.5 * syy;
    let azz = ruzz + w1 * qzz + iso + 0.5 * szz;
    let axy = ruxy + w1 * qxy + 0.5 * sxy;
    let axz = ruxz + w1 * qxz + 0.5 * sxz;
    let ayz = ruyz + w1 * qyz + 0.5 * syz;
    let jxs = 3.0 * (rho * ux + 0.5 * fx);
    let jys = 3.0 * (rho * uy + 0.5 * fy);
    let jzs = 3.0 * (rho * uz + 0.5 * fz);
    // Eq. 6: a_i [δρ + 3 c·j* + 4.5 A:cc − 1.5 tr A].
    let base = drho - 1.5 * (axx + ayy + azz);
    let bx = base + 4.5 * axx;
    let by = base + 4.5 * ayy;
    let bz = base + 4.5 * azz;
    let bxy = base + 4.5 * (axx + ayy);
    let bxz = base + 4.5 * (axx + azz);
    let byz = base + 4.5 * (ayy + azz);
    let kxy = 4.5 * (axy + axy);
    let kxz = 4.5 * (axz + axz);
    let kyz = 4.5 * (ayz + ayz);
    let w0 = 1.0 / 3.0;
    let ws = 1.0 / 18.0;
    let wd = 1.0 / 36.0;
    return array<f32, 19>(
        w0 * base,
        ws * (bx + jxs),
        ws * (bx - jxs),
        ws * (by + jys),
        ws * (by - jys),
        ws * (bz + jzs),
        ws * (bz - jzs),
        wd * (bxy + kxy + jxs + jys),
        wd * (bxy + kxy - jxs - jys),
        wd * (bxy - kxy + jxs - jys),
        wd * (bxy - kxy - jxs + jys),
        wd * (bxz + kxz + jxs + jzs),
        wd * (bxz + kxz - jxs - jzs),
        wd * (bxz - kxz + jxs - jzs),
        wd * (bxz - kxz - jxs + jzs),
        wd * (byz + kyz + jys + jzs),
        wd * (byz + kyz - jys - jzs),
        wd * (byz - kyz + jys - jzs),
        wd * (byz - kyz - jys + jzs),
    );
}
