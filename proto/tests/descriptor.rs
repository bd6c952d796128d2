//! The exposed FileDescriptorSet describes exactly the contract, in package `cairn.v1`, with no
//! options a non-Rust client would trip over.
#![allow(clippy::unwrap_used)]

use cairn_proto::{FILE_DESCRIPTOR_SET, MessageKind};
use prost::Message;

// The few fields of descriptor.proto this test reads (field numbers from descriptor.proto).
#[derive(Clone, PartialEq, Message)]
struct FileDescriptorSet {
    #[prost(message, repeated, tag = "1")]
    file: Vec<FileDescriptorProto>,
}

#[derive(Clone, PartialEq, Message)]
struct FileDescriptorProto {
    #[prost(string, optional, tag = "1")]
    name: Option<String>,
    #[prost(string, optional, tag = "2")]
    package: Option<String>,
    #[prost(message, repeated, tag = "4")]
    message_type: Vec<DescriptorProto>,
    #[prost(bytes = "vec", optional, tag = "8")]
    options: Option<Vec<u8>>,
    #[prost(string, optional, tag = "12")]
    syntax: Option<String>,
}

#[derive(Clone, PartialEq, Message)]
struct DescriptorProto {
    #[prost(string, optional, tag = "1")]
    name: Option<String>,
}

#[test]
fn descriptor_set_holds_every_message_of_package_cairn_v1() {
    let set = FileDescriptorSet::decode(FILE_DESCRIPTOR_SET).unwrap();
    let mut names: Vec<String> = Vec::new();
    for file in &set.file {
        let name = file.name.as_deref().unwrap();
        assert!(name.starts_with("cairn/v1/"), "{name}");
        assert_eq!(file.package.as_deref(), Some("cairn.v1"), "{name}");
        assert_eq!(file.syntax.as_deref(), Some("proto3"), "{name}");
        assert_eq!(file.options, None, "{name} sets file options");
        names.extend(file.message_type.iter().map(|m| m.name.clone().unwrap()));
    }
    assert_eq!(set.file.len(), 5);
    for kind in MessageKind::ALL {
        assert!(names.iter().any(|n| n == kind.name()), "{kind} missing");
    }
    assert!(names.iter().any(|n| n == "VersionProbe"));
}
