//! One module per subcommand, each with `Args` and `run`.

pub mod flight_args;
pub mod linearize;
pub mod trim;
