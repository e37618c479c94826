//! The committed `modelDescription/FourBarKED.xml` is what the variable table generates for
//! the built-in mechanism with the default mesh (what `ked export` packages), and the table obeys the standard's rules. To refresh the committed
//! file after a deliberate change: `KED_BLESS=1 cargo test --test model_description`.

use ked_fmu::fmi2::xml::{check_description, model_description_xml};
use ked_fmu::fmu::{Drive, export};
use ked_fmu::mechanism::Mechanism;

fn committed_path(identifier: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("modelDescription")
        .join(format!("{identifier}.xml"))
}

#[test]
fn committed_model_descriptions_are_up_to_date() {
    // What `ked export` packages: the benchmark with the default mesh.
    let mechanism = Mechanism::four_bar_benchmark().with_default_mesh();
    for drive in Drive::ALL {
        let identifier = drive.model_identifier();
        let md = export::description(&mechanism, drive, identifier);
        let xml = model_description_xml(&md);
        let path = committed_path(identifier);
        if std::env::var_os("KED_BLESS").is_some() {
            std::fs::write(&path, &xml).expect("write the model description");
        }
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == xml,
            "{} is stale: regenerate it with KED_BLESS=1 cargo test --test model_description",
            path.display()
        );
    }
}

#[test]
fn variable_tables_obey_the_standard() {
    let mechanism = Mechanism::four_bar_benchmark();
    for drive in Drive::ALL {
        let md = export::description(&mechanism, drive, drive.model_identifier());
        check_description(&md).expect("valid table");
        if drive == Drive::Torque {
            for name in ["crank.angle0", "crank.speed0", "drive.inertia"] {
                assert!(
                    md.variables.iter().any(|v| v.name == name),
                    "{name} missing"
                );
            }
        }
        for name in [
            "crank.angle",
            "crank.speed",
            "crank.acceleration",
            "crank.torque",
            "rocker.midspan.deflection",
            "rocker.midspan.stress",
            "coupler.midspan.deflection",
            "coupler.midspan.stress",
            "crank.length",
            "coupler.length",
            "rocker.length",
            "ground.length",
            "material.E",
            "material.G",
            "material.rho",
            "section.width",
            "section.height",
            "flywheel.inertia",
            "mesh.elements_per_link",
            "damping.alpha",
            "damping.beta",
            "gravity.y",
            "solver.max_step",
            "model.level",
            "init.steady_state",
        ] {
            assert!(
                md.variables.iter().any(|v| v.name == name),
                "variable {name} is missing"
            );
        }
    }
}

#[test]
fn guid_follows_the_mechanism() {
    let mechanism = Mechanism::four_bar_benchmark();
    let a = export::description(&mechanism, Drive::Angle, "FourBarKED").guid;
    let mut other = mechanism.clone();
    other.links[1].length = 0.95;
    let b = export::description(&other, Drive::Angle, "FourBarKED").guid;
    assert_ne!(a, b);
    // The identifier does not enter: one library serves an FMU under any name.
    assert_eq!(
        a,
        export::description(&mechanism, Drive::Angle, "Other").guid
    );
}
