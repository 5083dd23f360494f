//! One time step of the coupled model as a short list of named stages.
