//! One module per subcommand, each with `Args` and `run`.

pub mod flight_args;
pub mod floquet;
pub mod linearize;
pub mod simulate;
pub mod trim;
