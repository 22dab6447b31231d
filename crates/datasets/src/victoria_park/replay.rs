//! The replay schedule: the odometry and the laser scans of a [`Log`] merged into predict/update steps.

use super::Log;
use crate::{DatasetError, Warning, WarningKind};

/// One step: predict with (`speed`, `steering`) over `dt` from the previous step's time, then, when `scan` is
/// `Some(k)`, update with `log.scans[k]` (stamped exactly `time`; its detections may be none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayStep {
    pub time: f64,
    pub speed: f64,
    pub steering: f64,
    pub dt: f64,
    pub scan: Option<usize>,
}

/// A log as a time-ordered schedule of steps, and what was left out.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    pub steps: Vec<ReplayStep>,
    /// Scans stamped before the first odometry sample (the first ones of the data set, 21.819 s to 21.94 s).
    pub skipped_before_first_odometry: usize,
    /// One warning for the skipped scans, if any.
    pub warnings: Vec<Warning>,
}

/// Turns a log into steps. Odometry sample `i` holds its speed and steering over `[t_i, t_{i+1})`; the last one
/// holds until the last scan. A step is made at every odometry stamp and at every scan stamp; a scan at an
/// odometry stamp shares that stamp's step. Each step predicts from the previous step's time with the sample in
/// force over that interval, so a scan between two odometry stamps splits the sample's 25 ms into two steps.
///
/// The first step sits at the first odometry stamp with `dt = 0` and the car standing (nothing is known before
/// it), and carries a scan stamped exactly there. Scans before it cannot be placed on the car's path: they are
/// skipped, counted and reported in one [`WarningKind::BeforeFirstOdometry`] warning.
///
/// Errors: no odometry sample; stamps that are not finite or go back (a log from [`super::read`] has neither).
pub fn replay(log: &Log) -> Result<Replay, DatasetError> {
    let odometry = &log.odometry;
    let fail = |message: String| DatasetError::new(super::ODOMETRY_FILE, 0, message);
    let Some(first) = odometry.first() else {
        return Err(fail("no odometry sample: nothing to replay".into()));
    };
    let ordered = |times: Vec<f64>| {
        times.iter().all(|t| t.is_finite()) && times.windows(2).all(|w| w[0] <= w[1])
    };
    if !ordered(odometry.iter().map(|o| o.time).collect()) {
        return Err(fail("odometry stamps not finite and non-decreasing".into()));
    }
    if !ordered(log.scans.iter().map(|s| s.time).collect()) {
        return Err(DatasetError::new(
            super::SCANS_FILE,
            0,
            "scan stamps not finite and non-decreasing",
        ));
    }
    let skipped = log.scans.iter().take_while(|s| s.time < first.time).count();
    let mut steps = Vec::with_capacity(odometry.len() + log.scans.len());
    let mut scans = (skipped..log.scans.len()).peekable();
    let (mut now, mut in_force) = (first.time, None);
    let mut push = |time: f64, in_force: Option<usize>, scan: Option<usize>| {
        let (speed, steering) = in_force.map_or((0.0, 0.0), |i: usize| {
            (odometry[i].speed, odometry[i].steering)
        });
        steps.push(ReplayStep {
            time,
            speed,
            steering,
            dt: time - now,
            scan,
        });
        now = time;
    };
    for (i, sample) in odometry.iter().enumerate() {
        while let Some(&k) = scans.peek()
            && log.scans[k].time < sample.time
        {
            push(log.scans[k].time, in_force, Some(k));
            scans.next();
        }
        let at_stamp = scans.next_if(|&k| log.scans[k].time == sample.time);
        push(sample.time, in_force, at_stamp);
        // further scans at the same stamp get steps of their own, dt 0
        while let Some(k) = scans.next_if(|&k| log.scans[k].time == sample.time) {
            push(sample.time, Some(i), Some(k));
        }
        in_force = Some(i);
    }
    for k in scans {
        push(log.scans[k].time, in_force, Some(k));
    }
    let warnings = if skipped > 0 {
        vec![Warning::new(
            super::SCANS_FILE,
            0,
            WarningKind::BeforeFirstOdometry,
            format!(
                "{skipped} scans stamped before the first odometry sample ({} s) were skipped",
                first.time
            ),
        )]
    } else {
        Vec::new()
    };
    Ok(Replay {
        steps,
        skipped_before_first_odometry: skipped,
        warnings,
    })
}
