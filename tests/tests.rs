//! One integration-test binary (faster to link than one per file).

mod util;
// Input errors name the file and element; malformed input never panics.
mod compile;
// URDF collision meshes (STL, OBJ), package:// paths, mesh objects in trials and logs.
mod meshes;
// hand init: a hand folder scaffolded from a bare URDF.
mod hand_init;
// compare: hands ranked per grasp and condition.
mod compare;
// Forward-kinematics dimensions of the shipped hands against their documented numbers.
mod dimensions;
// Physics of closing: free-space preshapes, couplings, Barrett wrap and breakaway.
mod closing;
// The binary: exit codes and messages.
mod cli;
// Bad inputs: clear errors, no panic, no hang, no input changed.
mod corpus;
// Mapped execution (Algorithm 1), human references, replanning, determinism.
mod execute;
// Replay, verify, inspect, export of MCAP trial logs.
mod replay;
// Pictures of trials: renderer, figure, report.html.
mod render;
// Sweeps, MCAP logs, resume, shards.
mod sweep;
// The one trial door, parameter sweeps, committed results regenerate byte-identically.
mod trial;
// Sensing through sensors only: pads, joint torque, wrist force; known fixtures.
mod sensing;
// Vision building blocks: HOG, kNN, LSH, vote, rotation averaging, database file.
mod vision;
// Virtual-finger evaluation (SPEC §4) against hand-computed values.
mod vf;
