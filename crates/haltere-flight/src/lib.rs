//! Flapping-flight physics (filled by the flight core).
