//! The scenarios shipped with ekfslam, and their data, embedded in the binary: a built-in works from an installed
//! binary, far from the source tree. A built-in's data-set paths resolve to `builtin:<path>`, which the lowering
//! reads from [`DATA`] (so a resolved `scenario.toml` of a built-in runs from anywhere too).

use std::path::{Path, PathBuf};

/// Built-in scenarios: name and TOML text.
pub const SCENARIOS: &[(&str, &str)] = &[
    ("square", include_str!("../../../scenarios/square.toml")),
    ("octagon", include_str!("../../../scenarios/octagon.toml")),
    (
        "loop_closure",
        include_str!("../../../scenarios/loop_closure.toml"),
    ),
    ("freiburg", include_str!("../../../scenarios/freiburg.toml")),
    (
        "association_demo",
        include_str!("../../../scenarios/association_demo.toml"),
    ),
    (
        "huang_circle",
        include_str!("../../../scenarios/huang_circle.toml"),
    ),
    (
        "linear_gaussian",
        include_str!("../../../scenarios/linear_gaussian.toml"),
    ),
];

/// The data files built-ins refer to, by their path relative to the built-ins' folder.
pub const DATA: &[(&str, &str)] = &[
    (
        "data/freiburg/world.dat",
        include_str!("../../../scenarios/data/freiburg/world.dat"),
    ),
    (
        "data/freiburg/sensor_data.dat",
        include_str!("../../../scenarios/data/freiburg/sensor_data.dat"),
    ),
];

/// How an embedded data path is spelled.
pub const PREFIX: &str = "builtin:";

/// The text of a built-in scenario.
pub fn scenario(name: &str) -> Option<&'static str> {
    SCENARIOS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Whether a data-set path names embedded data.
pub fn is_embedded(p: &Path) -> bool {
    p.to_str().is_some_and(|s| s.starts_with(PREFIX))
}

/// The embedded spelling of a built-in's relative data path.
pub fn embedded_path(relative: &Path) -> PathBuf {
    PathBuf::from(format!("{PREFIX}{}", relative.display()))
}

/// The text of embedded data, by its embedded path.
pub fn embedded_data(p: &Path) -> Option<&'static str> {
    let rel = p.to_str()?.strip_prefix(PREFIX)?;
    DATA.iter().find(|(n, _)| *n == rel).map(|(_, t)| *t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ekfslam_sim as sim;

    /// The shipped Huang map is the draw of Huang's rule with the scenario's own seed (the `huang_map` example of
    /// `ekfslam-sim`), bit for bit: nobody picked it by hand.
    #[test]
    fn huang_circle_ships_the_draw_of_its_own_seed() {
        let text = crate::ScenarioText {
            name: "huang_circle".into(),
            base: crate::Base::Builtin,
            text: scenario("huang_circle").unwrap().to_string(),
        };
        let cfg = crate::lower::lower(&crate::load(&text, &[]).unwrap(), Path::new("huang_circle"))
            .unwrap();
        let setup = cfg.sim().unwrap();
        let sim::LandmarkLayout::List(list) = &setup.config.world.landmarks else {
            panic!("huang_circle ships a list layout")
        };
        let shipped: Vec<[f64; 2]> = list.iter().map(|l| l.position).collect();
        let drawn = sim::ring_band(cfg.seed, [0.0, 10.0], 10.0, 20, [0.5, 5.0]);
        assert_eq!(shipped.len(), 20);
        for (a, b) in shipped.iter().zip(&drawn) {
            assert_eq!(
                (a[0].to_bits(), a[1].to_bits()),
                (b[0].to_bits(), b[1].to_bits())
            );
        }
        assert_eq!(setup.config.robot.noise, sim::NoiseMode::Odometry);
    }
}
