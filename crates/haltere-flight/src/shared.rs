//! Owned, shared vehicles for the long-lived pipeline types ([`crate::average::Averager`],
//! [`crate::sim::Simulator`]), so that a binding or a parallel task can hold them without
//! a borrow.

use std::sync::Arc;

use crate::vehicle::Vehicle;

/// A vehicle given to a pipeline type: by reference (cloned once into an [`Arc`]), by value,
/// or already shared.
pub trait IntoShared {
    /// The shared vehicle.
    fn into_shared(self) -> Arc<Vehicle>;
}

impl IntoShared for &Vehicle {
    fn into_shared(self) -> Arc<Vehicle> {
        Arc::new(self.clone())
    }
}

impl IntoShared for Vehicle {
    fn into_shared(self) -> Arc<Vehicle> {
        Arc::new(self)
    }
}

impl IntoShared for Arc<Vehicle> {
    fn into_shared(self) -> Arc<Vehicle> {
        self
    }
}

impl IntoShared for &Arc<Vehicle> {
    fn into_shared(self) -> Arc<Vehicle> {
        Arc::clone(self)
    }
}
