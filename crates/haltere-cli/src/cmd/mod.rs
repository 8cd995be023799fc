//! One module per subcommand, each with `Args` and `run`.

pub mod analyze;
pub mod flight_args;
pub mod linearize;
pub mod reach;
pub mod reproduce;
pub mod study;
pub mod trim;
