//! Golden tests on the committed fixtures of `tests/golden/` (written by `gen.py` with rosbags,
//! xxhash and zenoh's serializer): Cairn's encodings equal rosbags' byte for byte, the
//! fixtures decode back to the samples, the type hashes, GIDs and attachments agree.

mod support;

use cairn_ros2::keys::{NodeInfo, Token, TopicInfo};
use cairn_ros2::msg::ALL_TYPES;
use cairn_ros2::qos::Qos;
use cairn_ros2::{Attachment, Gid, Limits};
use support::{golden_dir, hex, json, unhex};

#[test]
fn encodings_equal_rosbags_byte_for_byte() {
    let manifest = json("samples.json");
    let names: Vec<&str> = manifest
        .as_array()
        .expect("list")
        .iter()
        .map(|s| s["name"].as_str().expect("name"))
        .collect();
    let samples = support::samples::all();
    assert_eq!(
        names,
        samples.iter().map(|s| s.name).collect::<Vec<_>>(),
        "gen.py and samples.rs list different samples"
    );
    for (entry, s) in manifest.as_array().expect("list").iter().zip(&samples) {
        assert_eq!(entry["type"], s.type_name, "{}", s.name);
        let fixture = std::fs::read(golden_dir().join("cdr").join(format!("{}.cdr", s.name)))
            .expect("fixture");
        let ours = (s.encode)().expect("encode");
        assert_eq!(
            hex(&ours),
            hex(&fixture),
            "{}: Cairn's CDR differs from rosbags'",
            s.name
        );
    }
}

#[test]
fn fixtures_decode_to_the_samples() {
    let limits = Limits::default();
    for s in support::samples::all() {
        (s.validate)(&limits).unwrap_or_else(|e| panic!("{}: {e}", s.name));
        let fixture = std::fs::read(golden_dir().join("cdr").join(format!("{}.cdr", s.name)))
            .expect("fixture");
        let decoded =
            (s.decode_debug)(&fixture, &limits).unwrap_or_else(|e| panic!("{}: {e}", s.name));
        assert_eq!(decoded, s.debug, "{}", s.name);
    }
}

#[test]
fn type_hashes_match_rosbags_for_jazzy_and_kilted() {
    let hashes = json("hashes.json");
    let table = hashes.as_object().expect("map");
    assert_eq!(
        table.keys().collect::<Vec<_>>(),
        ALL_TYPES
            .iter()
            .map(|t| t.type_name)
            .collect::<Vec<_>>()
            .iter()
            .collect::<Vec<_>>(),
        "hashes.json and ALL_TYPES list different types"
    );
    for t in ALL_TYPES {
        let h = &table[t.type_name];
        assert_eq!(h["jazzy"], t.type_hash, "{} (jazzy)", t.type_name);
        assert_eq!(h["kilted"], t.type_hash, "{} (kilted)", t.type_name);
        let (pkg, name) = t.type_name.split_once("/msg/").expect("pkg/msg/Name");
        assert_eq!(t.dds_type_name, format!("{pkg}::msg::dds_::{name}_"));
    }
}

fn token_from_spec(spec: &serde_json::Value) -> Token {
    let s = |k: &str| spec[k].as_str().expect(k).to_string();
    let n = |k: &str| spec[k].as_u64().expect(k);
    let node = NodeInfo {
        domain_id: u32::try_from(n("domain_id")).expect("domain"),
        zid: s("zid"),
        node_id: n("node_id"),
        enclave: s("enclave"),
        namespace: s("namespace"),
        name: s("name"),
    };
    let topic = || TopicInfo {
        topic: s("topic"),
        dds_type_name: s("type"),
        type_hash: s("hash"),
        qos: Qos::from_keyexpr(&s("qos")).expect("qos"),
    };
    match spec["kind"].as_str().expect("kind") {
        "NN" => Token::node(node),
        "MP" => Token::publisher(node, n("entity_id"), topic()),
        "MS" => Token::subscription(node, n("entity_id"), topic()),
        other => panic!("kind {other}"),
    }
    .expect("token")
}

#[test]
fn tokens_and_gids_match_the_fixtures() {
    for spec in json("tokens.json").as_array().expect("list") {
        let token = token_from_spec(spec);
        assert_eq!(token.key_expr(), spec["key"].as_str().expect("key"));
        assert_eq!(token.gid().to_hex(), spec["gid"].as_str().expect("gid"));
        assert_eq!(Token::parse(&token.key_expr()).expect("parse"), token);
    }
    // The same profiles Cairn will use, built from the named constructors.
    let specs = json("tokens.json");
    assert_eq!(
        specs[1]["qos"],
        Qos::sensor_data().adapted().expect("qos").to_keyexpr()
    );
    assert_eq!(
        specs[2]["qos"],
        Qos::map().adapted().expect("qos").to_keyexpr()
    );
}

#[test]
fn attachments_match_zenohs_serializer() {
    for a in json("attachments.json").as_array().expect("list") {
        let gid: [u8; 16] = unhex(a["gid"].as_str().expect("gid"))
            .try_into()
            .expect("16");
        let att = Attachment {
            sequence_number: a["sequence_number"].as_i64().expect("seq"),
            source_timestamp: a["source_timestamp"].as_i64().expect("ts"),
            source_gid: Gid(gid),
        };
        let bytes = unhex(a["bytes"].as_str().expect("bytes"));
        assert_eq!(hex(&att.encode()), hex(&bytes));
        assert_eq!(Attachment::decode(&bytes).expect("decode"), att);
    }
}
