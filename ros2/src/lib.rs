//! ROS 2 over rmw_zenoh, without zenoh: everything a Cairn process needs to be a ROS 2 node on
//! an rmw_zenoh network, as pure functions from and to key expressions, payload bytes and
//! attachment bytes. The zenoh session stays in `cairn-transport`.
//!
//! - [`msg`]: the ROS 2 message types (serde structs in ROS field order), each a [`Message`]
//!   with its ROS and DDS type names, its RIHS01 type hash and its field rules.
//! - [`encode`] / [`decode`]: CDR payloads with the encapsulation header, as rmw_zenoh
//!   publishes them; [`decode`] bounds sizes ([`Limits`]), refuses NaN and infinities where
//!   they mean nothing, and never panics on garbage.
//! - [`keys`]: data keys (`<domain>/<topic>/<dds type>/<hash>`) and `@ros2_lv` liveliness
//!   tokens for nodes, publishers and subscriptions, built and parsed.
//! - [`qos`]: QoS profiles and the compact QoS string of tokens.
//! - [`Attachment`] and [`Gid`]: the 33-byte attachment of every publication and the entity
//!   ids it carries.
//!
//! Formats match rmw_zenoh 0.2.4+ on Jazzy and every Kilted release (README: sources, and
//! what Humble does differently).
//!
//! # Usage
//!
//! A node on domain 0 in namespace `/robot1` that takes `/robot1/scan` and publishes
//! `/robot1/cmd_vel`; the transport declares the tokens and the data keys with zenoh and
//! passes payloads and attachments through:
//!
//! ```
//! use cairn_ros2::keys::{IdCounter, NodeInfo, Token, TopicInfo};
//! use cairn_ros2::msg::geometry_msgs::Twist;
//! use cairn_ros2::msg::sensor_msgs::LaserScan;
//! use cairn_ros2::qos::Qos;
//! use cairn_ros2::{Attachment, Limits, PublisherSequence};
//!
//! # fn main() -> Result<(), cairn_ros2::Error> {
//! let limits = Limits::default();
//! let mut ids = IdCounter::new(); // one per zenoh session
//! let node = NodeInfo {
//!     domain_id: 0,
//!     zid: "8b20917502ee955ac4476e0266340d5c".into(), // session.zid().to_string()
//!     node_id: ids.next_id(),
//!     enclave: "/".into(),
//!     namespace: "/robot1".into(),
//!     name: "cairn_agent".into(),
//! };
//! // Liveliness tokens to declare: `ros2 node list` and `ros2 topic list` show them.
//! let node_token = Token::node(node.clone())?;
//! let scan = TopicInfo::of::<LaserScan>("/robot1/scan", Qos::sensor_data())?;
//! let scan_token = Token::subscription(node.clone(), ids.next_id(), scan.clone())?;
//! let cmd = TopicInfo::of::<Twist>("/robot1/cmd_vel", Qos::ros_default())?;
//! let cmd_token = Token::publisher(node, ids.next_id(), cmd.clone())?;
//! assert_eq!(node_token.key_expr(), "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%robot1/cairn_agent");
//! assert!(scan_token.key_expr().ends_with("/2::,5:,:,:,,"));
//!
//! // Subscribe on this key; decode each sample's payload (and attachment, if wanted).
//! assert!(scan.data_key(0)?.starts_with("0/robot1/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_"));
//! # let payload = cairn_ros2::encode(&LaserScan { range_max: 3.5, ..LaserScan::default() })?;
//! # let attachment = PublisherSequence::new(cairn_ros2::Gid::default()).next_attachment(1).encode();
//! let scan_msg: LaserScan = cairn_ros2::decode(&payload, &limits)?;
//! let meta = Attachment::decode(&attachment)?;
//! # assert_eq!((scan_msg.range_max, meta.sequence_number), (3.5, 1));
//!
//! // Publish on the command key with an attachment carrying the publisher's GID.
//! let mut sequence = PublisherSequence::new(cmd_token.gid());
//! let mut twist = Twist::default();
//! twist.linear.x = 0.2;
//! let payload = cairn_ros2::encode_checked(&twist, &limits)?;
//! let attachment = sequence.next_attachment(1_735_689_600_000_000_000).encode();
//! assert_eq!((cmd.data_key(0)?.len() > 0, payload.len(), attachment.len()), (true, 52, 33));
//! # Ok(())
//! # }
//! ```

mod attachment;
mod cdr;
mod error;
pub mod keys;
pub mod msg;
pub mod qos;

pub use attachment::{Attachment, Gid, PublisherSequence};
pub use cdr::{ENCAPSULATION_CDR_LE, Limits, Message, decode, encode, encode_checked};
pub use error::{Error, Path, Problem};
