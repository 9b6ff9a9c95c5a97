//! The lattice as built: area, mass, taper; every example spec builds a plate.

use crate::common::plate;
use shared::Spec;
use solid::Plate;

/// The lattice as built: plate area L × w, mass σ̄ × area (uniform) and the taper's mean
/// thickness 1, masses following b(x) (eq. 31), triangles covering the area once.
#[test]
fn lattice_area_mass_and_taper() {
    for a in [1.0, 5.0] {
        let p = plate(&[&format!("swimmer.taper_ratio={a}")]);
        let l = p.lattice();
        let w = l.width_leading;
        assert!(
            (l.area - l.length * w).abs() < 1e-9 * l.area,
            "{} {}",
            l.area,
            l.length * w
        );
        let mass: f64 = l.mass.iter().sum();
        let sigma = p.constants().areal_density;
        // Σ σ̄ b(x_i) A_i is the midpoint rule of ∫ σ(x) dA; exact for linear b.
        assert!(
            (mass / (sigma * l.area) - 1.0).abs() < 1e-9,
            "a = {a}: {}",
            mass / (sigma * l.area)
        );
        assert_eq!(
            l.triangles.len() as f64 * 3f64.sqrt() / 4.0 * l.spacing.powi(2),
            l.area
        );
        assert!(l
            .triangles
            .iter()
            .flatten()
            .all(|&v| l.plate_node[v as usize]));
    }
}

/// Every example spec of examples/ loads, validates and builds a plate.
#[test]
fn example_specs_build_plates() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let spec = Spec::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"));
        let p = Plate::from_spec(&spec).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!p.triangles().is_empty());
        count += 1;
    }
    assert!(count >= 7, "{count} examples");
}

/// Every ghost node of a free leading edge has a downstream plate partner to follow in x, for
/// trapezoids whose sloped leading edge meets the ghost column only diagonally too (an orphan
/// ghost keeps its x and anchors the plate: the Ch. 4 trapezoids with w_R < 1 swam at U = 0).
#[test]
fn every_ghost_has_a_partner() {
    for (wr, ar) in [
        (0.25, 6.25),
        (0.5, 3.75),
        (1.0, 2.5),
        (2.0, 1.875),
        (4.0, 1.5625),
    ] {
        for (length, ds) in [(16.0, 2.0), (50.0, 2.325)] {
            let p = plate(&[
                "swimmer.shape=\"trapezoid\"",
                &format!("swimmer.length={length}"),
                &format!("swimmer.node_spacing={ds}"),
                &format!("swimmer.width_ratio={wr}"),
                &format!("swimmer.aspect_ratio={ar}"),
            ]);
            let l = p.lattice();
            for g in (0..l.len()).filter(|&v| !l.plate_node[v]) {
                let partner = l.ghost_partner[g];
                assert!(
                    partner != u32::MAX && l.plate_node[partner as usize],
                    "w_R {wr}, L {length}: ghost at {:?} has no plate partner",
                    l.rest[g]
                );
                assert!(l.rest[partner as usize][0] > l.rest[g][0]);
            }
        }
    }
}
