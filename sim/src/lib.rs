//! Cairn simulator: worlds from real maps, simulated vehicles and lasers, a simulated lossy
//! network, the lockstep benchmark runner and the demo.

pub mod bench;
pub mod demo;
pub mod faults;
pub mod live;
pub mod lockstep;
pub mod mapcmd;
pub mod plot;
pub mod report;
pub mod world;

pub use cairn_faults::{net, rng};
