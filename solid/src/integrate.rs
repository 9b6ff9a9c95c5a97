//! Velocity Verlet, eqs. (21)–(25): half kick v(t+Δt/2) = v(t) + a(t) Δt/2, drift
//! r(t+Δt) = r(t) + v(t+Δt/2) Δt, then (after the forces) a(t+Δt) = F/m and the second half
//! kick v(t+Δt) = v(t+Δt/2) + a(t+Δt) Δt/2.

/// v += a Δt/2 (eqs. 22 and 25).
pub fn half_kick(vel: &mut [[f64; 3]], acc: &[[f64; 3]], dt: f64) {
    let h = 0.5 * dt;
    for (v, a) in vel.iter_mut().zip(acc) {
        v[0] += a[0] * h;
        v[1] += a[1] * h;
        v[2] += a[2] * h;
    }
}

/// r += v Δt (eq. 23).
pub fn drift(pos: &mut [[f64; 3]], vel: &[[f64; 3]], dt: f64) {
    for (r, v) in pos.iter_mut().zip(vel) {
        r[0] += v[0] * dt;
        r[1] += v[1] * dt;
        r[2] += v[2] * dt;
    }
}

/// a = F / m (eqs. 21, 24).
pub fn accelerate(acc: &mut [[f64; 3]], force: &[[f64; 3]], inv_mass: &[f64]) {
    for ((a, f), &im) in acc.iter_mut().zip(force).zip(inv_mass) {
        a[0] = f[0] * im;
        a[1] = f[1] * im;
        a[2] = f[2] * im;
    }
}
