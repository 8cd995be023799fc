//! One module per subcommand.
pub mod digitize;
pub mod kinematics;
