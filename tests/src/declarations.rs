//! The key table against what processes really declare: the `CAIRN_DECLARED` lines a process
//! prints with `CAIRN_DECLARATIONS` set, checked both ways against `keys::KEY_SPECS`.

use std::collections::BTreeSet;

use cairn_proto::keys::{self, Access, KEY_SPECS, KeyShape, Party};
use cairn_transport::{DECLARED_PREFIX, Declared};

/// A declaration as the key table sees it: the key's row and the robot the key names (`None`
/// for a `*` wildcard or a key without a robot).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Use {
    what: Declared,
    shape: KeyShape,
    robot: Option<u32>,
}

/// The declarations a process printed.
fn declared(log: &str) -> BTreeSet<(Declared, String)> {
    log.lines()
        .filter_map(|l| l.strip_prefix(DECLARED_PREFIX))
        .map(|json| {
            let v: serde_json::Value =
                serde_json::from_str(json).unwrap_or_else(|e| panic!("{json}: {e}"));
            let what = v["as"]
                .as_str()
                .and_then(Declared::parse)
                .unwrap_or_else(|| panic!("{json}: no known \"as\""));
            let key = v["key"]
                .as_str()
                .unwrap_or_else(|| panic!("{json}: no \"key\""));
            (what, key.to_owned())
        })
        .collect()
}

/// The key table's row of a declared key expression, with `*` standing for every robot.
fn classify(key_expr: &str) -> (KeyShape, Option<u32>) {
    let wildcard = key_expr.split('/').any(|c| c == "*");
    let concrete = key_expr.replace("/*", "/0");
    let key = keys::parse(&concrete).unwrap_or_else(|e| panic!("{key_expr}: {e}"));
    (key.shape(), if wildcard { None } else { key.robot() })
}

/// What the table says `party` declares on `spec`'s key, and whether it is declared for sure at
/// start-up (subscriptions, queryables, tokens) or only when there is something to send
/// (publishers, queries).
fn table_use(spec: &keys::KeySpec, party: Party) -> Vec<(Declared, bool)> {
    let mut out = Vec::new();
    if spec.publishers.contains(&party) {
        out.push(match spec.access {
            Access::Topic => (Declared::Publisher, false),
            Access::Queryable => (Declared::Queryable, true),
            Access::Token => (Declared::Token, true),
        });
    }
    if spec.subscribers.contains(&party) {
        out.push(match spec.access {
            Access::Topic => (Declared::Subscriber, true),
            Access::Queryable => (Declared::Query, false),
            Access::Token => (Declared::LivelinessSubscriber, true),
        });
    }
    out
}

/// Whether a key naming `robot` (or every robot) fits `party` of the process of robot `me`.
fn scope_fits(party: Party, robot: Option<u32>, me: Option<u32>, what: Declared) -> bool {
    match party {
        Party::OwnAgent => robot.is_some() && robot == me,
        // Peers' keys: subscribed for every robot at once, queried one peer at a time.
        Party::PeerAgents | Party::EveryAgent => match what {
            Declared::Query => robot.is_some() && robot != me,
            _ => robot.is_none(),
        },
        _ => true,
    }
}

/// Checks a process's printed declarations (`log`) against the table's rows for `parties`
/// (`me`: the process's robot, for an agent); panics naming the first mismatch.
pub fn check_declarations(name: &str, log: &str, parties: &[Party], me: Option<u32>) {
    let uses: Vec<Use> = declared(log)
        .into_iter()
        .map(|(what, key)| {
            let (shape, robot) = classify(&key);
            Use { what, shape, robot }
        })
        .collect();
    assert!(!uses.is_empty(), "{name} reported no declarations");
    // Everything declared is in the table.
    for u in &uses {
        let spec = keys::KeySpec::of(u.shape);
        let fits = parties.iter().any(|&p| {
            table_use(spec, p)
                .iter()
                .any(|&(what, _)| what == u.what && scope_fits(p, u.robot, me, u.what))
        });
        assert!(
            fits,
            "{name} declared {:?} on {} ({:?}), which the key table does not give it",
            u.what, spec.pattern, u.robot
        );
    }
    // Everything the table gives it for sure is declared.
    for spec in KEY_SPECS {
        for &p in parties {
            for (what, sure) in table_use(spec, p) {
                let found = uses.iter().any(|u| {
                    u.shape == spec.shape && u.what == what && scope_fits(p, u.robot, me, what)
                });
                assert!(
                    found || !sure,
                    "the key table says {} ({p:?}) declares {what:?} on {}, but it did not",
                    name,
                    spec.pattern
                );
            }
        }
    }
}
