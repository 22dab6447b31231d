//! JCBB's incremental joint test (the factor of the joint innovation covariance extended by two rows per
//! pairing) against the search it replaced, which rebuilt and refactored the joint `nu` and `S` at every node:
//! the same pairings, the same node count and budget outcome, and the same joint `d^2` to rounding, over random
//! scenes from sparse parks to dense grids, with the default budget and with one that runs out.

use ekfslam_ekf::association::{
    AssociationConfig, Gates, IndividualTable, Method, Predictions, StatePredictions, associate,
    joint_d2,
};
use ekfslam_ekf::{DMatrix, DVector, Matrix2, Measurement, Real, Vector2, Vector3, models};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The search as it was before the incremental test (kept as the oracle): the joint `nu`, `S` of every
/// hypothesis built by `Predictions::joint` and factored anew. Returns (pairs, joint d^2, nodes, exhausted).
fn rebuilding_jcbb(
    p: &impl Predictions,
    table: &IndividualTable,
    gates: &Gates,
    budget: u64,
) -> (Vec<(usize, usize)>, Real, u64, bool) {
    struct S<'a, P> {
        p: &'a P,
        table: &'a IndividualTable,
        gates: &'a Gates,
        order: Vec<usize>,
        budget: u64,
        nodes: u64,
        exhausted: bool,
        current: Vec<(usize, usize)>,
        best: Vec<(usize, usize)>,
        best_d2: Real,
    }
    impl<P: Predictions> S<'_, P> {
        fn can_improve(&self, pairings: usize, bound: Real) -> bool {
            pairings > self.best.len() || (pairings == self.best.len() && bound < self.best_d2)
        }
        fn visit(&mut self, level: usize, d2: Real) {
            if self.exhausted {
                return;
            }
            if self.nodes >= self.budget {
                self.exhausted = true;
                return;
            }
            self.nodes += 1;
            if level == self.order.len() {
                if self.can_improve(self.current.len(), d2) {
                    self.best = self.current.clone();
                    self.best_d2 = d2;
                }
                return;
            }
            let obs = self.order[level];
            let remaining = self.order.len() - level - 1;
            let table = self.table;
            for c in table.pairable(obs) {
                if self.current.iter().any(|&(_, l)| l == c.landmark) {
                    continue;
                }
                let pairings = self.current.len() + 1;
                if !self.can_improve(pairings + remaining, d2.max(c.d2)) {
                    continue;
                }
                self.current.push((obs, c.landmark));
                let (nu, s) = self.p.joint(&self.current).expect("joint");
                let d2_new = joint_d2(&nu, &s).expect("joint S positive definite");
                if d2_new <= self.gates.joint(pairings) {
                    self.visit(level + 1, d2_new);
                }
                self.current.pop();
                if self.exhausted {
                    return;
                }
            }
            if self.can_improve(self.current.len() + remaining, d2) {
                self.visit(level + 1, d2);
            }
        }
    }
    let order = (0..table.by_obs.len())
        .filter(|&o| table.pairable(o).next().is_some())
        .collect();
    let mut s = S {
        p,
        table,
        gates,
        order,
        budget,
        nodes: 0,
        exhausted: false,
        current: Vec::new(),
        best: Vec::new(),
        best_d2: 0.0,
    };
    s.visit(0, 0.0);
    (s.best, s.best_d2, s.nodes, s.exhausted)
}

/// A random scene: `n` landmarks uniform over a square of side `side` around the robot, the pose uncertain by
/// `sigma_pose` and correlated with the map, `k` of the nearest landmarks seen with noise plus `clutter`
/// returns.
fn scene(
    seed: u64,
    n: usize,
    side: Real,
    sigma_pose: [Real; 3],
    k: usize,
    clutter: usize,
) -> (DVector<Real>, DMatrix<Real>, Vec<Measurement>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut mean = DVector::zeros(3 + 2 * n);
    for j in 0..n {
        mean[3 + 2 * j] = rng.random_range(-side / 2.0..side / 2.0);
        mean[4 + 2 * j] = rng.random_range(-side / 2.0..side / 2.0);
    }
    let u = DMatrix::from_fn(3 + 2 * n, 3, |i, c| {
        if i < 3 {
            if i == c { sigma_pose[c] } else { 0.0 }
        } else {
            sigma_pose[c] * rng.random_range(-0.8..0.8) * if c == 2 { 5.0 } else { 1.0 }
        }
    });
    let mut cov = &u * u.transpose();
    for i in 3..3 + 2 * n {
        cov[(i, i)] += rng.random_range(0.01..0.1);
    }
    let noise = Normal::new(0.0, 1.0).unwrap();
    let truth = Vector3::new(
        sigma_pose[0] * noise.sample(&mut rng),
        sigma_pose[1] * noise.sample(&mut rng),
        sigma_pose[2] * noise.sample(&mut rng),
    );
    let mut seen: Vec<Vector2<Real>> = (0..n)
        .map(|j| Vector2::new(mean[3 + 2 * j], mean[4 + 2 * j]))
        .collect();
    seen.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let mut z: Vec<Measurement> = seen
        .iter()
        .take(k)
        .map(|m| {
            let h = models::range_bearing(&truth, m).z;
            Measurement::RangeBearing {
                range: h.x + 0.1 * noise.sample(&mut rng),
                bearing: h.y + 0.01 * noise.sample(&mut rng),
            }
        })
        .collect();
    for _ in 0..clutter {
        let at = rng.random_range(0..=z.len());
        z.insert(
            at,
            Measurement::RangeBearing {
                range: rng.random_range(1.0..side / 3.0),
                bearing: rng.random_range(-3.0..3.0),
            },
        );
    }
    (mean, cov, z)
}

fn q(_: usize, _: &Vector2<Real>) -> Matrix2<Real> {
    Matrix2::new(0.01, 0.0, 0.0, 1e-4)
}

#[test]
fn incremental_jcbb_returns_what_the_rebuilding_search_returned() {
    let mut rng = ChaCha8Rng::seed_from_u64(2001);
    let (mut searched, mut exhausted, mut multi) = (0, 0, 0);
    for seed in 0..150 {
        let n = rng.random_range(5..120);
        let side = rng.random_range(6.0..120.0);
        let sigma = [
            rng.random_range(0.05..1.5),
            rng.random_range(0.05..1.5),
            rng.random_range(0.005..0.08),
        ];
        let k = rng.random_range(1..16);
        let (mean, cov, z) = scene(seed, n, side, sigma, k, rng.random_range(0..4));
        let p = StatePredictions::new(&mean, &cov, &z, q).unwrap();
        for budget in [100_000, 40] {
            let config = AssociationConfig {
                jcbb_node_budget: budget,
                ..AssociationConfig::new(Method::Jcbb)
            };
            let gates = Gates::new(config.alpha, config.new_landmark_alpha).unwrap();
            let table = IndividualTable::build(&p, &gates).unwrap();
            let (pairs, d2, nodes, out) = rebuilding_jcbb(&p, &table, &gates, budget);
            let got = associate(&config, &p).unwrap();
            let what = format!("seed {seed} (n {n}, side {side:.0}, k {k}) budget {budget}");
            assert_eq!(got.pairings(), pairs, "{what}");
            assert_eq!(got.stats.jcbb_nodes, nodes, "{what}");
            assert_eq!(got.stats.budget_exhausted, out, "{what}");
            let got_d2 = got.stats.joint_d2.unwrap();
            assert!(
                (got_d2 - d2).abs() <= 1e-9 * d2.max(1.0),
                "{what}: d2 {got_d2} vs {d2}"
            );
            searched += usize::from(nodes > 20);
            exhausted += usize::from(out);
            multi += usize::from(pairs.len() >= 3);
        }
    }
    // the comparison has power: real searches, budgets that ran out, hypotheses of several pairings
    assert!(
        searched > 50 && exhausted > 10 && multi > 100,
        "{searched} {exhausted} {multi}"
    );
}

/// A joint covariance that is not positive definite is still an error naming the hypothesis: the incremental
/// test finds it in the Schur complement of the new pair, as the refactoring found it in the whole matrix.
#[test]
fn a_joint_covariance_that_is_not_positive_definite_is_still_an_error() {
    struct Degenerate;
    impl Predictions for Degenerate {
        fn observations(&self) -> usize {
            2
        }
        fn landmarks(&self) -> usize {
            2
        }
        fn individual(
            &self,
            _: usize,
            _: usize,
        ) -> Result<(Vector2<Real>, Matrix2<Real>), ekfslam_ekf::association::AssociationError>
        {
            Ok((Vector2::new(0.1, 0.0), Matrix2::identity()))
        }
        // the two pairs' innovations are perfectly correlated and more: S = [I 2I; 2I I] is indefinite
        fn joint(
            &self,
            pairs: &[(usize, usize)],
        ) -> Result<(DVector<Real>, DMatrix<Real>), ekfslam_ekf::association::AssociationError>
        {
            let p = pairs.len();
            let s = DMatrix::from_fn(2 * p, 2 * p, |r, c| {
                if r == c {
                    1.0
                } else if r % 2 == c % 2 {
                    2.0
                } else {
                    0.0
                }
            });
            Ok((
                DVector::from_fn(2 * p, |r, _| if r % 2 == 0 { 0.1 } else { 0.0 }),
                s,
            ))
        }
    }
    let err = associate(&AssociationConfig::new(Method::Jcbb), &Degenerate).unwrap_err();
    assert_eq!(
        err,
        ekfslam_ekf::association::AssociationError::JointNotPositiveDefinite {
            pairs: 2,
            first_obs: 0
        }
    );
}
