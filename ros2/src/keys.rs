//! rmw_zenoh's key expressions: data keys for topics, and liveliness tokens that make nodes,
//! publishers and subscriptions visible to `ros2 node list`, `ros2 topic list` and RViz.
//!
//! From rmw_zenoh `liveliness_utils.cpp` (`TopicInfo`, `Entity`, `mangle_name`) and
//! `docs/design.md`:
//!
//! - data key: `<domain_id>/<topic without its leading and trailing '/'>/<dds type>/<type hash>`,
//!   e.g. `0/robot1/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_64c1…d828`;
//! - node token: `@ros2_lv/<domain_id>/<zid>/<node_id>/<node_id>/NN/<enclave>/<namespace>/<name>`;
//! - endpoint token: `@ros2_lv/<domain_id>/<zid>/<node_id>/<entity_id>/<MP|MS|SS|SC>/<enclave>/`
//!   `<namespace>/<name>/<topic>/<dds type>/<type hash>/<qos>`,
//!
//! where enclave, namespace and topic are *mangled* (every `/` replaced by `%`, so `/` becomes
//! `%` and `/robot1` becomes `%robot1`), `<zid>` is the zenoh session id as zenoh prints it, and
//! node and entity ids come from one counter per session ([`IdCounter`]).

use crate::Message;
use crate::attachment::Gid;
use crate::error::Error;
use crate::qos::Qos;

/// The liveliness admin space, a hermetic zenoh namespace (`**` does not match it).
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// The key expression rmw_zenoh's graph cache subscribes to and queries: every token of a
/// domain, `@ros2_lv/<domain_id>/**`.
pub fn graph_key_expr(domain_id: u32) -> String {
    format!("{ADMIN_SPACE}/{domain_id}/**")
}

/// The data key of `topic` (a fully qualified name, `/scan` or `/robot1/scan`) for message type
/// `M` on `domain_id`.
pub fn topic_key<M: Message>(domain_id: u32, topic: &str) -> Result<String, Error> {
    topic_key_for(domain_id, topic, M::DDS_TYPE_NAME, M::TYPE_HASH)
}

/// [`topic_key`] for a type known only by its names.
pub fn topic_key_for(
    domain_id: u32,
    topic: &str,
    dds_type_name: &str,
    type_hash: &str,
) -> Result<String, Error> {
    check_fully_qualified("topic", topic)?;
    check_chunk("type name", dds_type_name)?;
    check_chunk("type hash", type_hash)?;
    Ok(format!(
        "{domain_id}/{}/{dds_type_name}/{type_hash}",
        strip_slashes(topic)
    ))
}

/// `strip_slashes` of rmw_zenoh: one leading and one trailing `/` removed.
fn strip_slashes(s: &str) -> &str {
    let s = s.strip_prefix('/').unwrap_or(s);
    s.strip_suffix('/').unwrap_or(s)
}

/// `mangle_name`: every `/` becomes `%`.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// `demangle_name`: every `%` becomes `/`.
pub fn demangle(name: &str) -> String {
    name.replace('%', "/")
}

fn bad(what: &'static str, value: &str, reason: &'static str) -> Error {
    Error::BadName {
        what,
        value: value.to_string(),
        reason,
    }
}

/// A ROS name token: `[A-Za-z_][A-Za-z0-9_]*`.
fn check_token(what: &'static str, whole: &str, token: &str) -> Result<(), Error> {
    let mut bytes = token.bytes();
    match bytes.next() {
        None => return Err(bad(what, whole, "has an empty component")),
        Some(b) if b.is_ascii_digit() => {
            return Err(bad(what, whole, "has a component starting with a digit"));
        }
        Some(_) => {}
    }
    if token
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_')
    {
        Ok(())
    } else {
        Err(bad(what, whole, "may only hold A-Z, a-z, 0-9, '_' and '/'"))
    }
}

/// A fully qualified topic name: `/` then tokens separated by single `/`, no trailing `/`
/// (`~` and substitutions must already be expanded, as rcl does before calling the rmw).
pub fn check_fully_qualified(what: &'static str, name: &str) -> Result<(), Error> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err(bad(what, name, "must start with '/'"));
    };
    if rest.is_empty() {
        return Err(bad(what, name, "is only '/'"));
    }
    rest.split('/').try_for_each(|t| check_token(what, name, t))
}

/// A node namespace or an enclave: `/`, or a fully qualified name.
fn check_namespace(what: &'static str, ns: &str) -> Result<(), Error> {
    if ns == "/" {
        Ok(())
    } else {
        check_fully_qualified(what, ns)
    }
}

/// One key chunk that must be non-empty and free of `/` and zenoh's special characters.
fn check_chunk(what: &'static str, s: &str) -> Result<(), Error> {
    if s.is_empty() {
        return Err(bad(what, s, "is empty"));
    }
    if s.contains(['/', '*', '$', '#', '?', '%']) || s.chars().any(char::is_whitespace) {
        return Err(bad(
            what,
            s,
            "holds '/', '%', whitespace or a zenoh special character",
        ));
    }
    Ok(())
}

/// A zenoh session id as zenoh prints it: 1 to 32 lowercase hex digits.
fn check_zid(zid: &str) -> Result<(), Error> {
    if zid.is_empty() || zid.len() > 32 {
        return Err(bad("zenoh id", zid, "must be 1 to 32 hex digits"));
    }
    if !zid.bytes().all(|b| matches!(b, b'0'..=b'9' | b'a'..=b'f')) {
        return Err(bad("zenoh id", zid, "must be lowercase hex"));
    }
    Ok(())
}

/// Hands out node and entity ids the way rmw_zenoh's context does
/// (`rmw_context_impl_s::get_next_entity_id`): one counter per zenoh session, from 0, shared
/// by nodes and every publisher, subscription, service and client of the session.
#[derive(Debug, Clone, Default)]
pub struct IdCounter {
    next: u64,
}

impl IdCounter {
    /// A counter that starts at 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// The next id.
    pub fn next_id(&mut self) -> u64 {
        let id = self.next;
        self.next += 1;
        id
    }
}

/// The kind of a graph entity, as the token's two letters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EntityKind {
    /// `NN`.
    Node,
    /// `MP`: message publisher.
    Publisher,
    /// `MS`: message subscription.
    Subscription,
    /// `SS`: service server.
    ServiceServer,
    /// `SC`: service client.
    ServiceClient,
}

impl EntityKind {
    /// The token's letters.
    pub fn as_str(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
            EntityKind::ServiceServer => "SS",
            EntityKind::ServiceClient => "SC",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "NN" => EntityKind::Node,
            "MP" => EntityKind::Publisher,
            "MS" => EntityKind::Subscription,
            "SS" => EntityKind::ServiceServer,
            "SC" => EntityKind::ServiceClient,
            _ => return None,
        })
    }
}

/// A node as its tokens name it.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct NodeInfo {
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u32,
    /// The zenoh session id, as zenoh prints it (`session.zid().to_string()`).
    pub zid: String,
    /// The node's id from the session's [`IdCounter`].
    pub node_id: u64,
    /// SROS enclave, `/` when none.
    pub enclave: String,
    /// Namespace, `/` for none, else e.g. `/robot1`.
    pub namespace: String,
    /// Node name, e.g. `cairn_agent`.
    pub name: String,
}

impl NodeInfo {
    /// Checks every component.
    pub fn validate(&self) -> Result<(), Error> {
        check_zid(&self.zid)?;
        check_namespace("enclave", &self.enclave)?;
        check_namespace("namespace", &self.namespace)?;
        check_token("node name", &self.name, &self.name)
    }
}

/// A publisher's or subscription's topic, type and QoS.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TopicInfo {
    /// Fully qualified topic name, e.g. `/robot1/scan`.
    pub topic: String,
    /// DDS type name, e.g. `sensor_msgs::msg::dds_::LaserScan_`.
    pub dds_type_name: String,
    /// RIHS01 type hash.
    pub type_hash: String,
    /// The QoS as the entity uses it (already [`Qos::adapted`]).
    pub qos: Qos,
}

impl TopicInfo {
    /// The topic info of a message type `M` on `topic` with the QoS requested by the
    /// application; the QoS is adapted as rmw_zenoh adapts it ([`Qos::adapted`]).
    pub fn of<M: Message>(topic: &str, requested: Qos) -> Result<Self, Error> {
        let info = Self {
            topic: topic.to_string(),
            dds_type_name: M::DDS_TYPE_NAME.to_string(),
            type_hash: M::TYPE_HASH.to_string(),
            qos: requested.adapted()?,
        };
        info.validate()?;
        Ok(info)
    }

    /// The data key on `domain_id`.
    pub fn data_key(&self, domain_id: u32) -> Result<String, Error> {
        topic_key_for(domain_id, &self.topic, &self.dds_type_name, &self.type_hash)
    }

    /// Checks every component.
    pub fn validate(&self) -> Result<(), Error> {
        check_fully_qualified("topic", &self.topic)?;
        check_chunk("type name", &self.dds_type_name)?;
        check_chunk("type hash", &self.type_hash)
    }
}

/// One liveliness token: a node, or an entity of a node.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Token {
    /// What the token announces.
    pub kind: EntityKind,
    /// The node (itself, or the one the entity belongs to).
    pub node: NodeInfo,
    /// The entity's id; a node's token repeats its node id.
    pub entity_id: u64,
    /// Topic or service of a non-node entity.
    pub topic: Option<TopicInfo>,
}

impl Token {
    /// The token of a node.
    pub fn node(node: NodeInfo) -> Result<Self, Error> {
        node.validate()?;
        Ok(Self {
            kind: EntityKind::Node,
            entity_id: node.node_id,
            node,
            topic: None,
        })
    }

    /// The token of a publisher (`MP`).
    pub fn publisher(node: NodeInfo, entity_id: u64, topic: TopicInfo) -> Result<Self, Error> {
        Self::endpoint(EntityKind::Publisher, node, entity_id, topic)
    }

    /// The token of a subscription (`MS`).
    pub fn subscription(node: NodeInfo, entity_id: u64, topic: TopicInfo) -> Result<Self, Error> {
        Self::endpoint(EntityKind::Subscription, node, entity_id, topic)
    }

    fn endpoint(
        kind: EntityKind,
        node: NodeInfo,
        entity_id: u64,
        topic: TopicInfo,
    ) -> Result<Self, Error> {
        node.validate()?;
        topic.validate()?;
        Ok(Self {
            kind,
            node,
            entity_id,
            topic: Some(topic),
        })
    }

    /// The key expression rmw_zenoh declares for this entity.
    pub fn key_expr(&self) -> String {
        let n = &self.node;
        let mut key = format!(
            "{ADMIN_SPACE}/{}/{}/{}/{}/{}/{}/{}/{}",
            n.domain_id,
            n.zid,
            n.node_id,
            self.entity_id,
            self.kind.as_str(),
            mangle(&n.enclave),
            mangle(&n.namespace),
            mangle(&n.name),
        );
        if let Some(t) = &self.topic {
            key.push('/');
            key.push_str(&mangle(&t.topic));
            key.push('/');
            key.push_str(&mangle(&t.dds_type_name));
            key.push('/');
            key.push_str(&mangle(&t.type_hash));
            key.push('/');
            key.push_str(&t.qos.to_keyexpr());
        }
        key
    }

    /// The entity's GID: what its publications carry in their attachment.
    pub fn gid(&self) -> Gid {
        Gid::from_token_key(&self.key_expr())
    }

    /// Parses a token another process declared (`Entity::make(keyexpr)`): 9 parts for a node,
    /// 13 for other entities, none empty, the admin space, a known kind, a decimal domain id,
    /// and a QoS string that parses. Stricter than rmw_zenoh: extra parts, and node and
    /// entity ids that are not decimal numbers, are refused; names are not re-validated, so
    /// tokens from other ROS 2 implementations still parse.
    pub fn parse(key: &str) -> Result<Self, Error> {
        let bad = |reason: &str| Error::BadToken {
            key: key.to_string(),
            reason: reason.to_string(),
        };
        let parts: Vec<&str> = key.split('/').collect();
        if parts.len() < 9 {
            return Err(bad("fewer than 9 parts"));
        }
        if parts.iter().any(|p| p.is_empty()) {
            return Err(bad("an empty part"));
        }
        if parts[0] != ADMIN_SPACE {
            return Err(bad("not under @ros2_lv"));
        }
        let kind = EntityKind::parse(parts[5]).ok_or_else(|| bad("unknown entity kind"))?;
        let number = |s: &str, what: &str| -> Result<u64, Error> {
            if s.bytes().all(|b| b.is_ascii_digit()) {
                s.parse().map_err(|_| bad(&format!("{what} out of range")))
            } else {
                Err(bad(&format!("{what} is not a decimal number")))
            }
        };
        let domain_id = u32::try_from(number(parts[1], "domain id")?)
            .map_err(|_| bad("domain id out of range"))?;
        let node = NodeInfo {
            domain_id,
            zid: parts[2].to_string(),
            node_id: number(parts[3], "node id")?,
            enclave: demangle(parts[6]),
            namespace: demangle(parts[7]),
            name: demangle(parts[8]),
        };
        let entity_id = number(parts[4], "entity id")?;
        let topic = match (kind, parts.len()) {
            (EntityKind::Node, 9) => None,
            (EntityKind::Node, _) => return Err(bad("a node token with more than 9 parts")),
            (_, 13) => Some(TopicInfo {
                topic: demangle(parts[9]),
                dds_type_name: demangle(parts[10]),
                type_hash: demangle(parts[11]),
                qos: Qos::from_keyexpr(parts[12])?,
            }),
            (_, _) => return Err(bad("an entity token without exactly 13 parts")),
        };
        Ok(Self {
            kind,
            node,
            entity_id,
            topic,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::sensor_msgs::LaserScan;
    use crate::msg::std_msgs::Header;

    const ZID: &str = "aac3178e146ba6f1fc6e6a4085e77f21";
    const STRING_HASH: &str =
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18";

    fn listener() -> NodeInfo {
        NodeInfo {
            domain_id: 2,
            zid: ZID.into(),
            node_id: 0,
            enclave: "/".into(),
            namespace: "/".into(),
            name: "listener".into(),
        }
    }

    #[test]
    fn design_md_data_keys() {
        let t = "std_msgs::msg::dds_::String_";
        assert_eq!(
            topic_key_for(0, "/chatter", t, STRING_HASH).unwrap(),
            format!("0/chatter/{t}/{STRING_HASH}")
        );
        assert_eq!(
            topic_key_for(0, "/robot1/chatter", t, STRING_HASH).unwrap(),
            format!("0/robot1/chatter/{t}/{STRING_HASH}")
        );
        assert_eq!(
            topic_key::<LaserScan>(7, "/robot1/scan").unwrap(),
            "7/robot1/scan/sensor_msgs::msg::dds_::LaserScan_/\
             RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828"
        );
    }

    #[test]
    fn design_md_tokens() {
        let node = Token::node(listener()).unwrap();
        assert_eq!(
            node.key_expr(),
            format!("@ros2_lv/2/{ZID}/0/0/NN/%/%/listener")
        );
        let sub = Token::subscription(
            listener(),
            10,
            TopicInfo {
                topic: "/chatter".into(),
                dds_type_name: "std_msgs::msg::dds_::String_".into(),
                type_hash: STRING_HASH.into(),
                qos: Qos::ros_default().adapted().unwrap(),
            },
        )
        .unwrap();
        assert_eq!(
            sub.key_expr(),
            format!(
                "@ros2_lv/2/{ZID}/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/\
                 {STRING_HASH}/::,10:,:,:,,"
            )
        );
        for t in [node, sub] {
            assert_eq!(Token::parse(&t.key_expr()).unwrap(), t);
        }
    }

    #[test]
    fn namespaces_are_mangled() {
        let node = NodeInfo {
            namespace: "/robot1".into(),
            name: "cairn_agent".into(),
            ..listener()
        };
        let t = Token::publisher(
            node,
            3,
            TopicInfo::of::<LaserScan>("/robot1/scan", Qos::sensor_data()).unwrap(),
        )
        .unwrap();
        let key = t.key_expr();
        assert!(
            key.ends_with(
                "/0/3/MP/%/%robot1/cairn_agent/%robot1%scan/sensor_msgs::msg::dds_::LaserScan_/\
                 RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828/2::,5:,:,:,,"
            ),
            "{key}"
        );
        assert_eq!(Token::parse(&key).unwrap(), t);
        assert_eq!(t.gid(), Gid::from_token_key(&key));
    }

    #[test]
    fn bad_names_are_refused() {
        for topic in [
            "scan", "/", "/scan/", "//scan", "/1scan", "/sc an", "/a//b", "/a/%b",
        ] {
            assert!(
                topic_key::<Header>(0, topic).is_err(),
                "{topic:?} should be refused"
            );
        }
        let mut n = listener();
        n.zid = "AAC3".into();
        assert!(Token::node(n).is_err());
        let mut n = listener();
        n.namespace = "robot1".into();
        assert!(Token::node(n).is_err());
        let mut n = listener();
        n.name = "my/node".into();
        assert!(Token::node(n).is_err());
    }

    #[test]
    fn broken_tokens_are_refused() {
        let good = format!("@ros2_lv/2/{ZID}/0/0/NN/%/%/listener");
        assert!(Token::parse(&good).is_ok());
        for key in [
            good.replace("@ros2_lv", "@ros2"),
            good.replace("/NN/", "/XX/"),
            good.replace("/2/", "/x/"),
            good.replace("/0/0/", "/0//"),
            format!("{good}/extra"),
            good.replace("/NN/", "/MP/"),
            format!("@ros2_lv/2/{ZID}/0/1/MP/%/%/n/%t/T_/H/::,10:,:,:"),
            format!("@ros2_lv/2/{ZID}/0/1/MP/%/%/n/%t/T_/H/::,10:,:,:,,/x"),
            "@ros2_lv/2".to_string(),
        ] {
            assert!(Token::parse(&key).is_err(), "{key}");
        }
    }

    #[test]
    fn ids_count_from_zero_across_entities() {
        let mut ids = IdCounter::new();
        assert_eq!((ids.next_id(), ids.next_id(), ids.next_id()), (0, 1, 2));
    }
}
