//! The ROS 2 adapter (feature `ros`): message layouts, and later the node's
//! topics, parameters and service on ros2-client + RustDDS.

pub mod msgs;
pub mod pipeline;
