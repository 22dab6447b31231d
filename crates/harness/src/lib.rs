pub use ekfslam_sim; pub use ekfslam_ekf;
