//! Fleet identities and the router's access control, derived from the key table.
//!
//! Every process of a secured fleet logs in to the router with a user name and a password
//! (zenoh's `usrpwd` authentication). The router's access-control list, with nothing allowed by
//! default, then lets each identity publish only what the key table
//! ([`cairn_proto::keys::KEY_SPECS`]) says its party publishes:
//!
//! | identity | publishes (puts, tokens, queryables and replies) |
//! |---|---|
//! | `robot-N` | robot N's keys whose publisher is its agent (`map/tiles`, `bid`, `cmd_vel`, …), its liveliness token, its `map/pull` queryable |
//! | `driver-N` | robot N's keys whose publisher is its driver or localiser (`odom`, `scan`, `localization`) |
//! | `coordinator` | the coordinator's keys (`coord/assignment`, `alive/coord/*`) |
//! | `sim` | the simulator's keys (`sim/truth`) and every robot's driver keys, as it stands in for the drivers |
//! | `viewer` | nothing |
//!
//! Every identity may subscribe, watch tokens and query anywhere under `cairn/<fleet>/`, and
//! receive anything there.
//!
//! With ROS 2 robots ([`RosAcl`]: `fleet-init --ros2-domain-id D`), robot N's topics live in the
//! namespace `/robotN` on domain D (rmw_zenoh keys `D/robotN/**`, zenoh-ext's `@adv` keys below
//! them, liveliness tokens `@ros2_lv/D/…/%robotN/…`). `robot-N` and `driver-N` may publish,
//! declare tokens and answer queries there (both: a ROS subscriber declares tokens and queries
//! on the topics it reads, so the split by key the Cairn keys have does not exist for ROS
//! topics); `sim` in every robot's namespace; everyone may read and ask on domain D. A router process's own session is not behind its access control
//! (zenoh applies it to the links), so the coordinator that embeds the router is trusted as the
//! router is.

use std::collections::BTreeSet;

use cairn_proto::keys::{Access, Fleet, KEY_SPECS, Party};
use serde_json::{Value, json};

/// Whose identity it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    /// Robot N's `cairn-agent`.
    Agent(u32),
    /// Robot N's driver and localisation system.
    Driver(u32),
    /// `cairn-coordinator`.
    Coordinator,
    /// `cairn-sim world`, standing in for every robot's driver.
    Simulator,
    /// A read-only observer (`cairn-sim demo`, a viewer, an operator's tool).
    Viewer,
}

impl Role {
    /// The user name (`robot-3`, `driver-3`, `coordinator`, `sim`, `viewer`).
    pub fn user(self) -> String {
        match self {
            Role::Agent(n) => format!("robot-{n}"),
            Role::Driver(n) => format!("driver-{n}"),
            Role::Coordinator => "coordinator".into(),
            Role::Simulator => "sim".into(),
            Role::Viewer => "viewer".into(),
        }
    }

    /// Every identity of a fleet of `robots`.
    pub fn all(robots: u32) -> Vec<Role> {
        let mut v = vec![Role::Coordinator, Role::Simulator, Role::Viewer];
        v.extend((0..robots).map(Role::Agent));
        v.extend((0..robots).map(Role::Driver));
        v
    }

    /// Whether this identity speaks for `party` on a key of robot `robot` (`None`: a key of
    /// no robot).
    fn speaks_for(self, party: Party, robot: Option<u32>) -> bool {
        match (self, party) {
            (Role::Agent(n), Party::OwnAgent) => robot == Some(n),
            (Role::Driver(n), Party::Driver | Party::Localizer) => robot == Some(n),
            (Role::Simulator, Party::Driver | Party::Localizer | Party::SimWorld) => true,
            (Role::Coordinator, Party::Coordinator) => true,
            _ => false,
        }
    }

    /// The keys this identity may publish on, by how: (puts and tokens, queryables and their
    /// replies). `robots` is the fleet size.
    pub fn publishes(self, fleet: &Fleet, robots: u32) -> (BTreeSet<String>, BTreeSet<String>) {
        let (mut puts, mut answers) = (BTreeSet::new(), BTreeSet::new());
        for spec in KEY_SPECS {
            let per_robot = spec.pattern.contains("/robot/<id>");
            let ids: Vec<Option<u32>> = if per_robot {
                (0..robots).map(Some).collect()
            } else {
                vec![None]
            };
            for id in ids {
                if !spec.publishers.iter().any(|&p| self.speaks_for(p, id)) {
                    continue;
                }
                let id_text = id.map_or_else(|| "*".to_owned(), |n| n.to_string());
                let key = spec
                    .pattern
                    .replace("<fleet>", fleet.as_str())
                    .replace("<id>", &id_text);
                match spec.access {
                    Access::Topic | Access::Token => puts.insert(key),
                    Access::Queryable => answers.insert(key),
                };
            }
        }
        (puts, answers)
    }
}

/// ROS 2 robots in a secured fleet: robot N's topics in namespace `/robotN` on `domain`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosAcl {
    /// `ROS_DOMAIN_ID`.
    pub domain: u32,
}

impl RosAcl {
    /// Robot `n`'s ROS keys: its namespace's data keys and the liveliness tokens of nodes in
    /// its namespace.
    pub fn robot_keys(self, n: u32) -> [String; 2] {
        let d = self.domain;
        [
            format!("{d}/robot{n}/**"),
            format!("@ros2_lv/{d}/*/*/*/*/*/%robot{n}/**"),
        ]
    }

    /// Everything of the domain (what everyone may read and ask about).
    pub fn domain_keys(self) -> [String; 2] {
        let d = self.domain;
        [format!("{d}/**"), format!("@ros2_lv/{d}/**")]
    }

    /// The ROS keys `role` may publish, declare tokens and answer queries on.
    pub fn publishes(self, role: Role, robots: u32) -> BTreeSet<String> {
        let ids: Vec<u32> = match role {
            Role::Agent(n) | Role::Driver(n) => vec![n],
            Role::Simulator => (0..robots).collect(),
            Role::Coordinator | Role::Viewer => Vec::new(),
        };
        ids.into_iter().flat_map(|n| self.robot_keys(n)).collect()
    }
}

/// The router's `access_control` section for a fleet of `robots` (zenoh's configuration
/// format, as JSON), with the ROS 2 robots' keys when `ros` is given.
pub fn access_control(fleet: &Fleet, robots: u32, ros: Option<RosAcl>) -> Value {
    let mut everything = vec![format!("cairn/{}/**", fleet.as_str())];
    if let Some(r) = ros {
        everything.extend(r.domain_keys());
    }
    let mut rules = vec![
        json!({
            "id": "receive",
            "messages": [
                "put", "reply", "liveliness_token", "declare_subscriber", "declare_queryable",
                "query", "declare_liveliness_subscriber", "liveliness_query"
            ],
            "flows": ["egress"],
            "permission": "allow",
            "key_exprs": everything,
        }),
        json!({
            "id": "ask",
            "messages": [
                "declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "query"
            ],
            "flows": ["ingress"],
            "permission": "allow",
            "key_exprs": everything,
        }),
    ];
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    for role in Role::all(robots) {
        let user = role.user();
        let (mut puts, mut answers) = role.publishes(fleet, robots);
        if let Some(r) = ros {
            let keys = r.publishes(role, robots);
            puts.extend(keys.iter().cloned());
            answers.extend(keys);
        }
        let mut own = vec!["receive".to_owned(), "ask".to_owned()];
        if !puts.is_empty() {
            rules.push(json!({
                "id": format!("{user}-publishes"),
                "messages": ["put", "liveliness_token"],
                "flows": ["ingress"],
                "permission": "allow",
                "key_exprs": puts,
            }));
            own.push(format!("{user}-publishes"));
        }
        if !answers.is_empty() {
            rules.push(json!({
                "id": format!("{user}-answers"),
                "messages": ["declare_queryable", "reply"],
                "flows": ["ingress"],
                "permission": "allow",
                "key_exprs": answers,
            }));
            own.push(format!("{user}-answers"));
        }
        subjects.push(json!({ "id": user, "usernames": [user] }));
        policies.push(json!({ "id": user, "rules": own, "subjects": [user] }));
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_identity_publishes_what_the_key_table_gives_its_party() {
        let fleet = Fleet::new("f").unwrap();
        let (puts, answers) = Role::Agent(3).publishes(&fleet, 5);
        assert!(puts.contains("cairn/f/robot/3/bid"));
        assert!(puts.contains("cairn/f/robot/3/cmd_vel"));
        assert!(puts.contains("cairn/f/robot/3/map/tiles"));
        assert!(puts.contains("cairn/f/alive/robot/3"));
        assert!(!puts.contains("cairn/f/robot/3/odom"), "the driver's");
        assert!(
            !puts
                .iter()
                .any(|k| k.contains("/robot/1/") || k.contains("coord"))
        );
        assert_eq!(
            answers,
            BTreeSet::from(["cairn/f/robot/3/map/pull".to_owned()])
        );
        let (driver, none) = Role::Driver(3).publishes(&fleet, 5);
        assert_eq!(
            driver,
            ["odom", "scan", "localization"]
                .iter()
                .map(|t| format!("cairn/f/robot/3/{t}"))
                .collect()
        );
        assert!(none.is_empty());
        let (coord, _) = Role::Coordinator.publishes(&fleet, 5);
        assert!(coord.contains("cairn/f/coord/assignment"));
        assert!(coord.iter().all(|k| !k.contains("/robot/")));
        let (sim, _) = Role::Simulator.publishes(&fleet, 2);
        assert!(sim.contains("cairn/f/sim/truth") && sim.contains("cairn/f/robot/1/scan"));
        assert_eq!(Role::Viewer.publishes(&fleet, 5), Default::default());
    }

    #[test]
    fn the_list_names_every_identity_once() {
        let fleet = Fleet::new("f").unwrap();
        let acl = access_control(&fleet, 3, None);
        assert_eq!(acl["default_permission"], "deny");
        let users: Vec<&str> = acl["subjects"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["usernames"][0].as_str().unwrap())
            .collect();
        assert_eq!(users.len(), 3 + 2 * 3);
        assert_eq!(users.iter().collect::<BTreeSet<_>>().len(), users.len());
    }

    #[test]
    fn ros_robots_get_their_own_namespace_only() {
        let fleet = Fleet::new("f").unwrap();
        let ros = RosAcl { domain: 4 };
        let agent = ros.publishes(Role::Agent(2), 3);
        assert!(agent.contains("4/robot2/**"));
        assert!(agent.contains("@ros2_lv/4/*/*/*/*/*/%robot2/**"));
        assert!(!agent.iter().any(|k| k.contains("robot1")));
        assert_eq!(ros.publishes(Role::Simulator, 3).len(), 6);
        assert!(ros.publishes(Role::Coordinator, 3).is_empty());
        let acl = access_control(&fleet, 3, Some(ros));
        let receive = &acl["rules"][0]["key_exprs"];
        assert!(
            receive.as_array().unwrap().iter().any(|k| k == "4/**"),
            "{receive}"
        );
        assert!(acl.to_string().contains("4/robot2/**"));
        assert!(
            !access_control(&fleet, 3, None)
                .to_string()
                .contains("robot2/**")
        );
    }
}
