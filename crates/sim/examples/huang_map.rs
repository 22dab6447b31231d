//! Prints the `[world.landmarks]` table of `scenarios/huang_circle.toml`: Huang et al.'s map rule
//! ([`ekfslam_sim::ring_band`]) for their 10 m circle, drawn once with a seed (the scenario's own by default).
//!
//! `cargo run -p ekfslam-sim --example huang_map -- [SEED]`
//!
//! The shipped map is the draw of the scenario's seed, whatever it makes a filter look like; other seeds give the
//! other draws the comparison note reports. A harness test checks that the shipped list is this draw.

/// The scenario's seed, which draws the shipped map.
const SCENARIO_SEED: u64 = 2010;

fn main() {
    let seed = match std::env::args().nth(1).map(|a| a.parse::<u64>()) {
        None => SCENARIO_SEED,
        Some(Ok(s)) => s,
        Some(Err(e)) => {
            eprintln!("usage: huang_map [SEED] (a non-negative integer): {e}");
            std::process::exit(2);
        }
    };
    // The path: a 10 m circle about (0, 10), started at the origin heading +x, counter-clockwise; 20 landmarks
    // 0.5–5 m from it, half inside and half outside.
    let points = ekfslam_sim::ring_band(seed, [0.0, 10.0], 10.0, 20, [0.5, 5.0]);
    println!(
        "# Huang et al.'s map rule drawn with seed {seed} (`cargo run -p ekfslam-sim --example huang_map -- {seed}`)."
    );
    println!("[world.landmarks]\nlayout = \"list\"\npoints = [");
    for p in &points {
        // `{:?}` prints the shortest text that parses back to the same f64.
        println!("    [{:?}, {:?}],", p[0], p[1]);
    }
    println!("]");
}
