//! Integration tests of `ekfslam-datasets`: the shipped Freiburg and MRCLAM data, hand-written UTIAS fixtures,
//! write/read round trips and arbitrary input.

mod util;

mod arbitrary_input;
mod freiburg;
mod hostile_input;
mod mrclam2;
mod round_trip;
mod utias;
mod utias_bad_input;
mod victoria_park;
