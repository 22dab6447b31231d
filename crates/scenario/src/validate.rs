//! The schema's rules: every number's range and the cross-field rules, each problem as a key path with a message
//! saying what would be valid. The world's rules (arena, obstacles, landmarks) have their one home in the simulator's
//! domain types (`ekfslam_sim::WorldConfig`); they are applied here to the lowered world, so a bad world is reported
//! at load time, located like every other problem.

use ekfslam_sim::SimError;

use crate::keys::{key_parts, key_path};
use crate::schema::*;

/// How far `dataset.odometry_delay_steps` may shift the odometry (rows, either way): 10 s at 0.02 s, far beyond
/// any actuation lag, so that a typo is caught.
pub const MAX_ODOMETRY_DELAY_STEPS: u64 = 500;

/// One broken rule.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// Key path in the one spelling of [`key_path`].
    pub key: String,
    pub message: String,
    /// Whether the message should quote the value found at `key` (the simulator's messages quote it themselves).
    pub show_value: bool,
}

/// Range checks: each returns `(key, message)` with a message saying what would be valid.
struct Checks {
    problems: Vec<Violation>,
}

impl Checks {
    fn fail(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.problems.push(Violation {
            key: key.into(),
            message: message.into(),
            show_value: true,
        });
    }
    /// A world rule broken, as the simulator reports it.
    fn world(&mut self, e: SimError) {
        let (key, message) = match e {
            SimError::InvalidValue { field, reason } => (key_path(key_parts(&field)), reason),
            SimError::DuplicateLandmarkId { .. } => ("world.landmarks.ids".into(), e.to_string()),
            other => ("world.landmarks".into(), other.to_string()),
        };
        let message = message
            .strip_prefix(&format!("{key}: "))
            .map(str::to_string)
            .unwrap_or(message);
        self.problems.push(Violation {
            key,
            message,
            show_value: false,
        });
    }
    /// The simulator's rules for `section`, applied to the lowered `config` and reported at the scenario's keys in the
    /// scenario's units ([`crate::convert::schema_key`]).
    fn sim_rules<C>(&mut self, section: &str, rules: &[ekfslam_sim::FieldRule<C>], config: &C) {
        for r in rules {
            let (key, scale) = crate::convert::schema_key(&format!("{section}.{}", r.field));
            for (index, value) in r.violations(config) {
                let key = match index {
                    Some(i) => format!("{key}[{i}]"),
                    None => key.clone(),
                };
                if value.is_finite() {
                    self.fail(key, r.rule.describe(scale));
                } else {
                    self.fail(key, "must be a finite number");
                }
            }
        }
    }
    fn finite(&mut self, key: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(key, "must be a finite number");
        }
        v.is_finite()
    }
    fn positive(&mut self, key: &str, v: f64) {
        if self.finite(key, v) && v <= 0.0 {
            self.fail(key, "must be > 0");
        }
    }
    fn non_negative(&mut self, key: &str, v: f64) {
        if self.finite(key, v) && v < 0.0 {
            self.fail(key, "must be >= 0");
        }
    }
    fn in_range(&mut self, key: &str, v: f64, lo: f64, hi: f64, lo_open: bool, hi_open: bool) {
        if !self.finite(key, v) {
            return;
        }
        let ok_lo = if lo_open { v > lo } else { v >= lo };
        let ok_hi = if hi_open { v < hi } else { v <= hi };
        if !(ok_lo && ok_hi) {
            let l = if lo_open { '(' } else { '[' };
            let h = if hi_open { ')' } else { ']' };
            self.fail(key, format!("must be in {l}{lo}, {hi}{h}"));
        }
    }
}

/// The longest scenario `name` (ASCII): it names output files, and file names are limited to 255 bytes.
pub const MAX_NAME_LEN: usize = 100;

/// The largest `filter.prior_variance`, m²: σ = 10⁶ m, the largest arena coordinate.
pub const MAX_PRIOR_VARIANCE: f64 = 1e12;

impl Scenario {
    /// Checks every number's range and the cross-field rules; one [`Violation`] per problem.
    pub fn validate(&self) -> Vec<Violation> {
        let mut c = Checks {
            problems: Vec::new(),
        };
        let name_ok = |n: &str| {
            !n.is_empty()
                && !n.starts_with('.')
                && n.chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch))
        };
        if !name_ok(&self.name) {
            c.fail(
                "name",
                "must be letters, digits, '-', '_' or '.' (not first): it names output files",
            );
        } else if self.name.len() > MAX_NAME_LEN {
            c.fail(
                "name",
                format!(
                    "has {} characters; at most {MAX_NAME_LEN}: it names output files (`<name>-mc.rrd`), whose \
                     names the file system limits",
                    self.name.len()
                ),
            );
        }
        if self.seed > i64::MAX as u64 {
            c.fail(
                "seed",
                format!("must be in [0, {}] (a TOML integer)", i64::MAX),
            );
        }
        c.in_range("dt", self.dt, 0.0, 10.0, true, false);
        if self.steps == 0 {
            c.fail("steps", "must be >= 1");
        }
        self.robot.check(&mut c);
        self.sensor.check(&mut c);
        self.filter.check(&mut c);
        if let Some(w) = &self.world
            && let Err(e) = crate::convert::world_config(w).validate_fields()
        {
            c.world(e);
        }
        if let Some(p) = &self.plan {
            let limits = crate::convert::plan_limits(&self.controller);
            for v in crate::convert::sim_plan(p).violations(&limits) {
                let (key, scale) = crate::convert::schema_key(&v.field);
                let message = if v.value.is_finite() {
                    let bound = v
                        .bound_from
                        .map(|b| format!(" ({})", crate::convert::schema_key(b).0));
                    format!("{}{}", v.rule.describe(scale), bound.unwrap_or_default())
                } else {
                    "must be a finite number".into()
                };
                c.fail(key, message);
            }
        }
        match (&self.dataset, &self.world, &self.plan) {
            (Some(d), _, _) => d.check(&mut c),
            (None, None, _) => c.fail(
                "world",
                "a [world] section is required (or a [dataset] to replay)",
            ),
            (None, Some(_), None) => c.fail(
                "plan",
                "a [plan] section is required (or a [dataset] to replay)",
            ),
            (None, Some(_), Some(_)) => {}
        }
        if self.dataset.is_some() && (self.world.is_some() || self.plan.is_some()) {
            c.fail(
                "dataset",
                "a scenario replays a [dataset] or simulates a [world] with a [plan], not both",
            );
        }
        let known_ids = self.filter.association == Association::KnownIds;
        if !self.sensor.report_ids && known_ids && self.dataset.is_none() {
            c.fail(
                "sensor.report_ids",
                "anonymous detections need a data association other than \"known_ids\": set filter.association = \"nn\", \"gnn\" or \"jcbb\", or report_ids = true",
            );
        }
        if !known_ids && !self.filter.variant.0.associates_without_ids() {
            c.fail(
                "filter.association",
                "association without ids is offered by the ekf, fej and oc variants: set one of them, or association = \"known_ids\"",
            );
        }
        if let Some(d) = &self.dataset {
            match (d.ids.unwrap_or(DatasetIds::Known), known_ids) {
                (DatasetIds::Hidden, true) => c.fail(
                    "dataset.ids",
                    "hidden ids need a data association: set filter.association = \"nn\", \"gnn\" or \"jcbb\"",
                ),
                (DatasetIds::Known, false) => c.fail(
                    "filter.association",
                    "a filter that associates without ids would ignore the data set's ids: set dataset.ids = \"hidden\" (they then score the association)",
                ),
                _ => {}
            }
        }
        if self.output.gospa_order < 1.0 || !self.output.gospa_order.is_finite() {
            c.fail("output.gospa_order", "must be a finite number >= 1");
        }
        c.positive("output.gospa_cutoff", self.output.gospa_cutoff);
        match (self.dataset.as_ref().map(|d| d.format), self.filter.motion_noise) {
            (Some(DatasetFormat::Freiburg), MotionNoiseKind::Alphas) => c.fail(
                "filter.motion_noise",
                "the freiburg format records odometry increments: use \"additive\" with filter.additive_r",
            ),
            (Some(DatasetFormat::Utias), MotionNoiseKind::Additive) => c.fail(
                "filter.motion_noise",
                "utias logs are replayed in intervals of varying length, where a fixed R per step is meaningless: use \"alphas\"",
            ),
            _ => {}
        }
        if self.output.loop_closure_gap == 0 {
            c.fail("output.loop_closure_gap", "must be >= 1");
        }
        c.problems
    }
}

impl Robot {
    fn check(&self, c: &mut Checks) {
        c.sim_rules(
            "robot",
            ekfslam_sim::RobotConfig::RULES,
            &crate::convert::robot_config(self),
        );
        for (i, v) in self.initial_sigma.iter().enumerate() {
            c.non_negative(&format!("robot.initial_sigma[{i}]"), *v);
        }
    }
}

impl Sensor {
    fn check(&self, c: &mut Checks) {
        c.sim_rules(
            "sensor",
            ekfslam_sim::SensorConfig::RULES,
            &crate::convert::sensor_config(self),
        );
        if let Err(rule) = ekfslam_sim::SensorConfig::range_order(self.min_range, self.max_range) {
            c.fail("sensor.max_range", rule);
        }
    }
}

impl Filter {
    fn check(&self, c: &mut Checks) {
        if let Some(a) = self.alphas {
            for (i, v) in a.iter().enumerate() {
                c.non_negative(&format!("filter.alphas[{i}]"), *v);
            }
        }
        for (i, v) in self.additive_r.iter().flatten().enumerate() {
            c.non_negative(&format!("filter.additive_r[{i}]"), *v);
        }
        let options = [
            ("filter.sigma_range", self.sigma_range),
            ("filter.sigma_range_per_m", self.sigma_range_per_m),
            ("filter.sigma_bearing_deg", self.sigma_bearing_deg),
            ("filter.sigma_xy", self.sigma_xy),
        ];
        for (key, v) in options {
            if let Some(v) = v {
                c.non_negative(key, v);
            }
        }
        if let Some(s) = self.initial_sigma {
            for (i, v) in s.iter().enumerate() {
                c.non_negative(&format!("filter.initial_sigma[{i}]"), *v);
            }
        }
        c.positive("filter.prior_variance", self.prior_variance);
        if self.prior_variance > MAX_PRIOR_VARIANCE {
            c.fail(
                "filter.prior_variance",
                format!(
                    "must be <= {MAX_PRIOR_VARIANCE:e} m² (σ = 10⁶ m, the arena limit): beyond, the innovation \
                     covariance overflows or loses the measurement noise to rounding"
                ),
            );
        }
        // The thresholds' rules live with the association and the landmark manager; reported at our keys.
        if let Err(ekfslam_ekf::association::AssociationError::InvalidConfig {
            field, valid, ..
        }) =
            ekfslam_ekf::association::Gates::new(self.association_alpha, self.new_landmark_alpha)
        {
            let key = match field {
                "alpha" => "filter.association_alpha",
                _ => "filter.new_landmark_alpha",
            };
            c.fail(key, format!("must be {valid}"));
        }
        if self.jcbb_node_budget == 0 {
            c.fail("filter.jcbb_node_budget", "must be >= 1");
        }
        let management = self.management();
        if let Err(ekfslam_ekf::landmarks::ManagementError::InvalidConfig {
            field, valid, ..
        }) = management.validate()
        {
            c.fail(format!("filter.{field}"), format!("must be {valid}"));
        }
    }

    /// The landmark-management thresholds of this section.
    pub fn management(&self) -> ekfslam_ekf::landmarks::ManagementConfig {
        ekfslam_ekf::landmarks::ManagementConfig {
            confirm_sightings: self.confirm_sightings,
            confirm_window: self.confirm_window,
            quality_gain: self.quality_gain,
            min_quality: self.min_quality,
            min_searches: self.min_searches,
        }
    }
}

impl Dataset {
    fn check(&self, c: &mut Checks) {
        match self.format {
            DatasetFormat::Freiburg => {
                if self.sensor_data.is_none() {
                    c.fail(
                        "dataset.sensor_data",
                        "the freiburg format needs `sensor_data` (path to sensor_data.dat)",
                    );
                }
                if self.dir.is_some() {
                    c.fail(
                        "dataset.dir",
                        "`dir` is for the utias format; use `world` and `sensor_data`",
                    );
                }
                if self.odometry_scale.is_some() {
                    c.fail(
                        "dataset.odometry_scale",
                        "is for the utias format (velocity odometry); the freiburg format has increments",
                    );
                }
                if self.odometry_delay_steps.is_some() {
                    c.fail(
                        "dataset.odometry_delay_steps",
                        "is for the utias format (velocity odometry on a fixed grid)",
                    );
                }
            }
            DatasetFormat::Utias => {
                if self.dir.is_none() {
                    c.fail(
                        "dataset.dir",
                        "the utias format needs `dir` (the folder with RobotN_*.dat)",
                    );
                }
                if !(1..=5).contains(&self.robot) {
                    c.fail("dataset.robot", "must be in 1..=5");
                }
                if let Some(scale) = self.odometry_scale {
                    for (i, s) in scale.iter().enumerate() {
                        c.positive(&format!("dataset.odometry_scale[{i}]"), *s);
                    }
                }
                if let Some(d) = self.odometry_delay_steps
                    && d.unsigned_abs() > MAX_ODOMETRY_DELAY_STEPS
                {
                    c.fail(
                        "dataset.odometry_delay_steps",
                        format!(
                            "must lie within ±{MAX_ODOMETRY_DELAY_STEPS} rows (±{} s at 0.02 s)",
                            MAX_ODOMETRY_DELAY_STEPS as f64 * 0.02
                        ),
                    );
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::keys::lookup_value;

    fn square() -> Scenario {
        toml::from_str(crate::builtins::scenario("square").unwrap()).unwrap()
    }

    /// Every key a rule names is a key of the schema (so it can be located, and is never a silent typo).
    fn assert_schema_keys(s: &Scenario) -> Vec<Violation> {
        let v = s.validate();
        for p in &v {
            assert!(
                lookup_value(s, &p.key).is_some(),
                "`{}` is not a key of the schema ({})",
                p.key,
                p.message
            );
        }
        v
    }

    #[test]
    fn every_simulator_rule_is_reported_at_a_key_of_the_schema_in_its_units() {
        let s = square();
        let fields = ekfslam_sim::RobotConfig::RULES
            .iter()
            .map(|r| ("robot", r.field))
            .chain(
                ekfslam_sim::SensorConfig::RULES
                    .iter()
                    .map(|r| ("sensor", r.field)),
            );
        for (section, field) in fields {
            let (key, _) = crate::convert::schema_key(&format!("{section}.{field}"));
            assert!(
                lookup_value(&s, &key).is_some(),
                "{section}.{field} maps to `{key}`, not a key of the schema"
            );
        }
        let mut s = square();
        s.sensor.fov_deg = 400.0;
        s.sensor.sigma_bearing_deg = -1.0;
        s.sensor.min_range = f64::NAN;
        let v = assert_schema_keys(&s);
        let message = |key: &str| {
            v.iter()
                .find(|p| p.key == key)
                .map(|p| p.message.clone())
                .unwrap_or_default()
        };
        assert_eq!(
            message("sensor.fov_deg"),
            "must be in (0, 360]",
            "in degrees, not radians"
        );
        assert_eq!(message("sensor.sigma_bearing_deg"), "must be >= 0");
        assert_eq!(message("sensor.min_range"), "must be a finite number");
        assert_eq!(v.len(), 3, "{v:#?}");

        // The plan's rules too, with the bound named at its own key and in its units.
        let mut s = square();
        s.controller.omega_max_deg = 30.0;
        s.plan = Some(Plan::Circle {
            v: 0.1,
            omega_deg: 45.0,
            duration: 10.0,
        });
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 1, "{v:#?}");
        assert_eq!(v[0].key, "plan.omega_deg");
        assert_eq!(
            v[0].message,
            "must be within ±30 (controller.omega_max_deg)"
        );
    }

    #[test]
    fn an_odometry_delay_is_bounded_and_only_for_utias() {
        let utias = |delay: i64| {
            let mut s: Scenario =
                toml::from_str(include_str!("../../../scenarios/mrclam2_r1.toml")).unwrap();
            if let Some(d) = s.dataset.as_mut() {
                d.odometry_delay_steps = Some(delay);
            }
            assert_schema_keys(&s)
        };
        assert_eq!(utias(MAX_ODOMETRY_DELAY_STEPS as i64), vec![]);
        assert_eq!(utias(-(MAX_ODOMETRY_DELAY_STEPS as i64)), vec![]);
        for bad in [MAX_ODOMETRY_DELAY_STEPS as i64 + 1, i64::MIN] {
            let v = utias(bad);
            assert_eq!(v.len(), 1, "{v:#?}");
            assert_eq!(v[0].key, "dataset.odometry_delay_steps");
            assert!(v[0].message.contains("±500 rows"), "{}", v[0].message);
        }
        let mut s: Scenario =
            toml::from_str(crate::builtins::scenario("freiburg").unwrap()).unwrap();
        s.dataset.as_mut().unwrap().odometry_delay_steps = Some(3);
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 1, "{v:#?}");
        assert_eq!(v[0].key, "dataset.odometry_delay_steps");
    }

    #[test]
    fn every_rule_names_a_key_of_the_schema() {
        let mut s = square();
        assert_eq!(s.validate(), vec![]);
        s.name = "../x".into();
        s.dt = 0.0;
        s.steps = 0;
        s.robot.radius = -1.0;
        s.robot.initial_pose[2] = f64::NAN;
        s.robot.initial_sigma[1] = -1.0;
        s.robot.alphas[5] = -1.0;
        s.sensor.min_range = 6.0;
        s.sensor.fov_deg = 400.0;
        s.sensor.sigma_range = -1.0;
        s.sensor.sigma_range_per_m = -1.0;
        s.sensor.sigma_bearing_deg = -1.0;
        s.sensor.sigma_xy = -1.0;
        s.sensor.p_detect = 2.0;
        s.sensor.clutter_rate = -1.0;
        s.sensor.period = 0;
        s.sensor.report_ids = false;
        s.filter.alphas = Some([-1.0; 6]);
        s.filter.additive_r = Some([-1.0; 3]);
        s.filter.sigma_range = Some(-1.0);
        s.filter.sigma_range_per_m = Some(-1.0);
        s.filter.sigma_bearing_deg = Some(-1.0);
        s.filter.sigma_xy = Some(-1.0);
        s.filter.initial_sigma = Some([-1.0; 3]);
        s.filter.prior_variance = 0.0;
        s.controller.v_max = 0.0;
        s.controller.omega_max_deg = 0.0;
        s.controller.goal_tolerance = 0.0;
        s.output.loop_closure_gap = 0;
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 38, "one problem per broken rule: {v:#?}");
        assert!(v.iter().any(|p| p.key == "robot.alphas[5]"));

        let mut s = square();
        s.plan = Some(Plan::Schedule {
            segments: vec![Segment {
                v: f64::INFINITY,
                omega_deg: f64::NAN,
                duration: -1.0,
            }],
        });
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 3, "{v:#?}");
        assert_eq!(v[0].key, "plan.segments[0].v");

        let mut s = square();
        s.plan = Some(Plan::Waypoints {
            points: vec![[f64::NAN, 0.0]],
            laps: 0,
        });
        assert_eq!(assert_schema_keys(&s).len(), 2);
    }

    /// Regression: a 200 000-character `name` validated and then failed on the file name; `prior_variance = 1e300`
    /// validated and then failed at the first update.
    #[test]
    fn a_long_name_and_an_absurd_prior_variance_are_refused_with_their_limit() {
        let mut s = square();
        s.name = "a".repeat(200_000);
        s.filter.prior_variance = 1e300;
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 2, "{v:#?}");
        assert!(
            v[0].message.contains("has 200000 characters; at most 100"),
            "{v:#?}"
        );
        assert!(v[1].message.contains("must be <= 1e12"), "{v:#?}");
        s.name = "a".repeat(MAX_NAME_LEN);
        s.filter.prior_variance = MAX_PRIOR_VARIANCE;
        assert_eq!(s.validate(), vec![]);
    }

    #[test]
    fn world_rules_are_the_simulator_s_reported_at_schema_keys() {
        let mut s = square();
        let w = s.world.as_mut().unwrap();
        w.obstacles = vec![Obstacle::Circle {
            center: [1.0, 1.0],
            radius: -0.5,
        }];
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 1, "{v:#?}");
        assert_eq!(v[0].key, "world.obstacles[0].radius");
        assert!(
            v[0].message.contains("must be positive"),
            "{}",
            v[0].message
        );

        let mut s = square();
        s.world.as_mut().unwrap().landmarks = Landmarks::List {
            points: vec![[0.0, 0.0], [1.0, 0.0]],
            ids: Some(vec![3, 3]),
        };
        let v = assert_schema_keys(&s);
        assert_eq!(v[0].key, "world.landmarks.ids");
        assert!(v[0].message.contains("id 3 appears more than once"));
    }

    #[test]
    fn association_rules_name_their_keys() {
        // Thresholds out of range, reported at the [filter] keys through the library's own rules.
        let mut s = square();
        s.filter.association = Association::Jcbb;
        s.filter.association_alpha = 1.5;
        s.filter.jcbb_node_budget = 0;
        s.filter.confirm_window = 1;
        s.output.gospa_order = 0.5;
        s.output.gospa_cutoff = 0.0;
        let v = assert_schema_keys(&s);
        let keys: Vec<&str> = v.iter().map(|p| p.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "filter.association_alpha",
                "filter.jcbb_node_budget",
                "filter.confirm_window",
                "output.gospa_order",
                "output.gospa_cutoff"
            ],
            "{v:#?}"
        );
        let mut s = square();
        s.filter.new_landmark_alpha = 0.1; // wider than the pairing gate's alpha: not a wider gate
        assert_eq!(assert_schema_keys(&s)[0].key, "filter.new_landmark_alpha");

        // Only the ekf, fej and oc variants associate without ids: the others are refused, not silently run with
        // known ids.
        let mut s = square();
        s.filter.association = Association::Nn;
        s.filter.variant = Variant(ekfslam_ekf::FilterKind::Ukf);
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 1, "{v:#?}");
        assert_eq!(v[0].key, "filter.association");
        assert!(
            v[0].message.contains("ekf, fej and oc variants"),
            "{}",
            v[0].message
        );

        // Anonymous detections with an association: fine; with known ids: refused.
        let mut s = square();
        s.sensor.report_ids = false;
        s.filter.association = Association::Gnn;
        assert!(assert_schema_keys(&s).is_empty());
        s.filter.association = Association::KnownIds;
        assert_eq!(assert_schema_keys(&s)[0].key, "sensor.report_ids");
    }

    #[test]
    fn hidden_data_set_ids_and_an_association_go_together() {
        let mut s: Scenario =
            toml::from_str(crate::builtins::scenario("freiburg").unwrap()).unwrap();
        assert!(assert_schema_keys(&s).is_empty());
        s.dataset.as_mut().unwrap().ids = Some(DatasetIds::Hidden);
        let v = assert_schema_keys(&s);
        assert_eq!(v.len(), 1, "{v:#?}");
        assert_eq!(v[0].key, "dataset.ids");
        s.filter.association = Association::Jcbb;
        assert!(assert_schema_keys(&s).is_empty());
        s.dataset.as_mut().unwrap().ids = None;
        assert_eq!(assert_schema_keys(&s)[0].key, "filter.association");
    }
}
