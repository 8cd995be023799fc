//! Time-synchronous averaging of wingbeats (see below).
