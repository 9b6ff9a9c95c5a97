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
