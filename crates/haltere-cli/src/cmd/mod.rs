//! One module per subcommand, each with `Args` and `run`.

pub mod analyze;
pub mod digitize;
pub mod flight_args;
pub mod floquet;
pub mod identify;
pub mod kinematics;
pub mod linearize;
pub mod reach;
pub mod reproduce;
pub mod simulate;
pub mod study;
pub mod trim;
