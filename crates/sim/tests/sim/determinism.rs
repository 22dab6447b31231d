//! One seed, bit-identical results; independent streams.

use crate::util::{base_config, sim};
use ekfslam_sim::{Control, Detection, Measurement, Scan, SimConfig, Simulator, StepResult};

fn commands(k: usize) -> Control {
    Control::new(
        0.5 + 0.3 * (k as f64 * 0.05).sin(),
        0.4 * (k as f64 * 0.031).cos(),
    )
}

fn run(config: SimConfig, seed: u64, steps: usize) -> (Vec<StepResult>, Vec<Option<Scan>>) {
    let mut s = sim(config, seed);
    let mut results = Vec::new();
    let mut scans = vec![s.scan()];
    for k in 0..steps {
        results.push(s.step(commands(k)));
        scans.push(s.scan());
    }
    (results, scans)
}

fn step_bits(r: &StepResult) -> [u64; 6] {
    [
        r.pose.x,
        r.pose.y,
        r.pose.theta,
        r.applied.v,
        r.applied.omega,
        r.gamma,
    ]
    .map(f64::to_bits)
}

fn detection_bits(d: &Detection) -> (Option<u32>, [u64; 2]) {
    let z = match d.z {
        Measurement::RangeBearing { range, bearing } => [range.to_bits(), bearing.to_bits()],
        Measurement::Cartesian { x, y } => [x.to_bits(), y.to_bits()],
    };
    (d.id, z)
}

type ScanBits = Vec<(Option<u32>, [u64; 2])>;

fn scan_bits(scans: &[Option<Scan>]) -> Vec<Option<ScanBits>> {
    scans
        .iter()
        .map(|s| {
            s.as_ref()
                .map(|s| s.detections.iter().map(detection_bits).collect())
        })
        .collect()
}

#[test]
fn same_seed_gives_bit_identical_trajectories_and_detections() {
    let (a, sa) = run(base_config(), 42, 300);
    let (b, sb) = run(base_config(), 42, 300);
    assert_eq!(
        a.iter().map(step_bits).collect::<Vec<_>>(),
        b.iter().map(step_bits).collect::<Vec<_>>()
    );
    assert_eq!(
        a.iter().map(|r| r.bumped).collect::<Vec<_>>(),
        b.iter().map(|r| r.bumped).collect::<Vec<_>>()
    );
    assert_eq!(scan_bits(&sa), scan_bits(&sb));
    let total: usize = sa.iter().flatten().map(|s| s.detections.len()).sum();
    assert!(
        total > 300,
        "the comparison must cover real detections, got {total}"
    );
}

#[test]
fn different_seeds_differ() {
    let (a, sa) = run(base_config(), 1, 50);
    let (b, sb) = run(base_config(), 2, 50);
    assert_ne!(
        a.iter().map(step_bits).collect::<Vec<_>>(),
        b.iter().map(step_bits).collect::<Vec<_>>()
    );
    assert_ne!(scan_bits(&sa), scan_bits(&sb));
}

#[test]
fn sensor_settings_do_not_change_the_true_trajectory() {
    let (reference, _) = run(base_config(), 9, 200);
    type Change = Box<dyn Fn(&mut SimConfig)>;
    let variants: Vec<Change> = vec![
        Box::new(|c| c.sensor.p_detect = 0.3),
        Box::new(|c| c.sensor.clutter_rate = 20.0),
        Box::new(|c| c.sensor.fov = 1.0),
        Box::new(|c| c.sensor.sigma_bearing = 0.3),
        Box::new(|c| c.sensor.report_ids = false),
        Box::new(|c| c.sensor.kind = ekfslam_sim::MeasurementKind::Cartesian),
        Box::new(|c| c.sensor.period = 3),
    ];
    for change in variants {
        let mut config = base_config();
        change(&mut config);
        let (other, _) = run(config, 9, 200);
        assert_eq!(
            reference.iter().map(step_bits).collect::<Vec<_>>(),
            other.iter().map(step_bits).collect::<Vec<_>>()
        );
    }
}

#[test]
fn detection_probability_does_not_change_the_noise_of_what_is_seen() {
    // Landmark noise is drawn for every landmark whatever p_detect is, so a landmark seen in both runs has
    // bit-identical measurements.
    let mut full = base_config();
    full.sensor.p_detect = 1.0;
    full.sensor.clutter_rate = 0.0;
    let mut half = full.clone();
    half.sensor.p_detect = 0.5;
    let (_, sf) = run(full, 5, 40);
    let (_, sh) = run(half, 5, 40);
    let mut shared = 0;
    for (f, h) in sf.iter().zip(&sh) {
        let (Some(f), Some(h)) = (f, h) else {
            panic!("period 1 scans every step")
        };
        assert!(h.detections.len() <= f.detections.len());
        for d in &h.detections {
            let twin = f
                .detections
                .iter()
                .find(|e| e.id == d.id)
                .expect("seen with p_detect = 1");
            assert_eq!(detection_bits(d), detection_bits(twin));
            shared += 1;
        }
    }
    assert!(shared > 100, "{shared}");
}

#[test]
fn noise_free_runs_do_not_depend_on_the_seed() {
    let mut config = base_config();
    config.noise_free = true;
    let (a, sa) = run(config.clone(), 1, 100);
    let (b, sb) = run(config, 2, 100);
    assert_eq!(
        a.iter().map(step_bits).collect::<Vec<_>>(),
        b.iter().map(step_bits).collect::<Vec<_>>()
    );
    assert_eq!(scan_bits(&sa), scan_bits(&sb));
}

#[test]
fn the_simulator_can_move_to_another_thread() {
    fn assert_send<T: Send>(_: &T) {}
    let s = Simulator::new(base_config(), 0).expect("valid config");
    assert_send(&s);
    let handle = std::thread::spawn(move || {
        let mut s = s;
        s.step(Control::new(1.0, 0.0)).pose.x
    });
    assert!(handle.join().expect("thread ran") > 0.0);
}
