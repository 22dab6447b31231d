//! The integration tests of ekfslam-ekf, one binary.

mod anonymous;
mod arc_to_odometry;
mod association;
mod closed_form;
mod course_exact;
mod eif;
mod iekf;
mod innovation_gate;
mod jacobians;
mod jcbb_incremental;
mod nees;
mod noise_and_nis;
mod noise_model;
mod oracle_agreement;
mod properties;
mod regressions;
mod ukf;
mod util;
mod variants;
mod variants_car_and_association;
