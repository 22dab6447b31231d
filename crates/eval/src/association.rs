//! Scoring data association against the truth labels the filter never sees.
//!
//! Every observation has a [`Label`] (the true landmark it came from, clutter, or unknown) and a [`Fate`] (what
//! the filter did with it: paired with one of its landmarks, started a new landmark, or rejected it). A filter
//! landmark's **origin** is the label of the observation that started it. Then, per scan:
//!
//! - **correct** pairing: an observation of true landmark A paired with a landmark whose origin is A;
//! - **wrong** pairing: an observation of A paired with a landmark whose origin is another true landmark: the
//!   correction used the wrong landmark;
//! - an observation of A paired with a landmark born from **clutter** *adopts* it: the landmark's origin becomes
//!   A and the pairing counts as correct (and as `adopted`). Clutter has no identity that A could be confused
//!   with; a return that falls near a true landmark starts a slot that the landmark's own observations then
//!   maintain, and scoring every later sighting of A as wrong would count one early initialisation error
//!   dozens of times. The initialisation itself is counted (clutter accepted), and its effect on the map shows
//!   in GOSPA's localisation part;
//! - **clutter accepted**: a clutter return paired, or made into a landmark;
//! - **missed re-observation**: an observation of A rejected while A is mapped (some live landmark has origin A):
//!   it was seen and gated out.
//!
//! and of the map (the filter's confirmed landmarks, after the scan):
//!
//! - **duplicates**: confirmed landmarks beyond the first with the same true origin;
//! - **spurious**: confirmed landmarks whose origin is clutter ([`Scorer::spurious_ever`] counts every one
//!   confirmed during the run, even if removed later).
//!
//! Observations with an unknown label are counted nowhere. Pure bookkeeping: no geometry, no filter.

use std::collections::{BTreeMap, BTreeSet};

/// Where an observation truly came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Label {
    Landmark(u64),
    Clutter,
    Unknown,
}

/// What the filter did with an observation; landmarks are named by the filter's own ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fate {
    Paired(u64),
    New(u64),
    Rejected,
}

/// How one observation was scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Paired with its own landmark (or adopted a clutter-born one).
    Correct,
    /// Paired with `landmark`, whose origin is another true landmark.
    Wrong { landmark: u64, origin: Label },
    /// Started a landmark (a true one, or clutter accepted as a landmark).
    New,
    /// Clutter paired with a mapped landmark.
    ClutterPaired,
    /// Rejected: a missed re-observation when `missed`, else a first sighting or clutter left out.
    Rejected { missed: bool },
    /// No truth label: not scored.
    Unscored,
}

/// The association counts of one scan (or, summed, of a run).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ScanScore {
    /// Observations of true landmarks (the denominator of the error rates).
    pub landmark_observations: usize,
    pub correct: usize,
    pub wrong: usize,
    pub clutter_accepted: usize,
    /// Of the clutter accepted, the returns paired with a mapped landmark (the others started one).
    pub clutter_paired: usize,
    pub missed: usize,
    /// Clutter-born landmarks adopted by a true landmark (see the module documentation).
    pub adopted: usize,
}

impl std::ops::AddAssign for ScanScore {
    fn add_assign(&mut self, o: Self) {
        self.landmark_observations += o.landmark_observations;
        self.correct += o.correct;
        self.wrong += o.wrong;
        self.clutter_accepted += o.clutter_accepted;
        self.clutter_paired += o.clutter_paired;
        self.missed += o.missed;
        self.adopted += o.adopted;
    }
}

/// Counts of the confirmed map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MapScore {
    pub duplicates: usize,
    pub spurious: usize,
}

/// The origins of the filter's live landmarks, kept across scans.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scorer {
    origin: BTreeMap<u64, Label>,
    spurious_confirmed: BTreeSet<u64>,
}

impl Scorer {
    pub fn new() -> Self {
        Self::default()
    }

    /// Scores one scan, given each observation's label and fate; `removed` are the landmarks the filter deleted
    /// at the end of the scan (their origins are forgotten after the scan is scored).
    pub fn scan(&mut self, observations: &[(Label, Fate)], removed: &[u64]) -> ScanScore {
        self.scan_verdicts(observations, removed).0
    }

    /// [`Scorer::scan`] with each observation's [`Verdict`].
    pub fn scan_verdicts(
        &mut self,
        observations: &[(Label, Fate)],
        removed: &[u64],
    ) -> (ScanScore, Vec<Verdict>) {
        let mapped: BTreeSet<u64> = self
            .origin
            .values()
            .filter_map(|l| match l {
                Label::Landmark(t) => Some(*t),
                _ => None,
            })
            .collect();
        let mut score = ScanScore::default();
        let mut verdicts = Vec::with_capacity(observations.len());
        for &(label, fate) in observations {
            if let Fate::New(id) = fate {
                self.origin.insert(id, label);
            }
            let verdict = match (label, fate) {
                (Label::Landmark(t), Fate::Paired(id)) => {
                    score.landmark_observations += 1;
                    match self.origin.get(&id).copied() {
                        Some(Label::Landmark(o)) if o == t => {
                            score.correct += 1;
                            Verdict::Correct
                        }
                        Some(Label::Clutter) => {
                            // A clutter-born landmark that a true landmark's observation pairs with is adopted.
                            self.origin.insert(id, Label::Landmark(t));
                            score.correct += 1;
                            score.adopted += 1;
                            Verdict::Correct
                        }
                        origin => {
                            score.wrong += 1;
                            Verdict::Wrong {
                                landmark: id,
                                origin: origin.unwrap_or(Label::Unknown),
                            }
                        }
                    }
                }
                (Label::Landmark(t), Fate::Rejected) => {
                    score.landmark_observations += 1;
                    let missed = mapped.contains(&t);
                    score.missed += usize::from(missed);
                    Verdict::Rejected { missed }
                }
                (Label::Landmark(_), Fate::New(_)) => {
                    score.landmark_observations += 1;
                    Verdict::New
                }
                (Label::Clutter, Fate::Paired(_)) => {
                    score.clutter_accepted += 1;
                    score.clutter_paired += 1;
                    Verdict::ClutterPaired
                }
                (Label::Clutter, Fate::New(_)) => {
                    score.clutter_accepted += 1;
                    Verdict::New
                }
                (Label::Clutter, Fate::Rejected) => Verdict::Rejected { missed: false },
                (Label::Unknown, _) => Verdict::Unscored,
            };
            verdicts.push(verdict);
        }
        for id in removed {
            self.origin.remove(id);
        }
        (score, verdicts)
    }

    /// The origin of a live filter landmark.
    pub fn origin(&self, id: u64) -> Option<Label> {
        self.origin.get(&id).copied()
    }

    /// Duplicates and spurious landmarks among the `confirmed` ones (filter ids); remembers the spurious ones.
    pub fn map(&mut self, confirmed: &[u64]) -> MapScore {
        let mut per_truth: BTreeMap<u64, usize> = BTreeMap::new();
        let mut score = MapScore::default();
        for id in confirmed {
            match self.origin(*id) {
                Some(Label::Landmark(t)) => *per_truth.entry(t).or_default() += 1,
                Some(Label::Clutter) => {
                    score.spurious += 1;
                    self.spurious_confirmed.insert(*id);
                }
                Some(Label::Unknown) | None => {}
            }
        }
        score.duplicates = per_truth.values().map(|n| n - 1).sum();
        score
    }

    /// Landmarks confirmed from clutter at any time of the run so far (removed or not).
    pub fn spurious_ever(&self) -> usize {
        self.spurious_confirmed.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Fate::*;
    use Label::*;

    #[test]
    fn a_constructed_run_with_one_wrong_pairing_is_scored_as_such() {
        let mut s = Scorer::new();
        // Scan 1: landmarks 10 and 11 start filter landmarks 0 and 1; a clutter return starts 2.
        let a = s.scan(
            &[
                (Landmark(10), New(0)),
                (Landmark(11), New(1)),
                (Clutter, New(2)),
            ],
            &[],
        );
        assert_eq!(
            a,
            ScanScore {
                landmark_observations: 2,
                clutter_accepted: 1,
                ..ScanScore::default()
            }
        );
        // Scan 2: 10 paired right, 11 paired with 0 (wrong), clutter rejected, 10 seen twice: the second start
        // a duplicate (filter landmark 3); filter landmark 2 (clutter) removed.
        let b = s.scan(
            &[
                (Landmark(10), Paired(0)),
                (Landmark(11), Paired(0)),
                (Clutter, Rejected),
                (Landmark(10), New(3)),
            ],
            &[2],
        );
        assert_eq!(
            b,
            ScanScore {
                landmark_observations: 3,
                correct: 1,
                wrong: 1,
                ..ScanScore::default()
            }
        );
        assert_eq!(s.origin(2), None);
        assert_eq!(
            s.map(&[0, 1, 3]),
            MapScore {
                duplicates: 1,
                spurious: 0
            }
        );
        // Scan 3: 11 gated out while mapped (missed); clutter paired with landmark 1 (accepted); a new clutter
        // landmark 4 is confirmed (spurious).
        let c = s.scan(
            &[
                (Landmark(11), Rejected),
                (Clutter, Paired(1)),
                (Clutter, New(4)),
                (Landmark(99), Rejected),
            ],
            &[],
        );
        assert_eq!(
            c,
            ScanScore {
                landmark_observations: 2,
                missed: 1,
                clutter_accepted: 2,
                clutter_paired: 1,
                ..ScanScore::default()
            }
        );
        assert_eq!(
            s.map(&[0, 1, 3, 4]),
            MapScore {
                duplicates: 1,
                spurious: 1
            }
        );
        s.scan(&[], &[4]);
        assert_eq!(s.map(&[0, 1, 3]).spurious, 0);
        assert_eq!(s.spurious_ever(), 1);
        // Scan 5: clutter starts 5; landmark 12 pairs with it (adopted), then landmark 10 pairs with it (wrong).
        s.scan(&[(Clutter, New(5))], &[]);
        let e = s.scan(&[(Landmark(12), Paired(5))], &[]);
        assert_eq!((e.correct, e.adopted, e.wrong), (1, 1, 0));
        assert_eq!(s.origin(5), Some(Landmark(12)));
        let (f, v) = s.scan_verdicts(&[(Landmark(10), Paired(5))], &[]);
        assert_eq!((f.correct, f.wrong), (0, 1));
        assert_eq!(
            v,
            [Verdict::Wrong {
                landmark: 5,
                origin: Landmark(12)
            }]
        );
    }
}
