//! Virtual-finger evaluation (SPEC §4). Pure functions; no Rapier types.
