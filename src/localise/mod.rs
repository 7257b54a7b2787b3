//! Stage 7a: route localisation over a location graph and its descriptors.
