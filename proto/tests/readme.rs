//! The README's key table is a rendering of `keys::KEY_SPECS`, so the docs cannot drift from the
//! code. On a mismatch the test prints the table it expects.
#![allow(clippy::unwrap_used)]

use cairn_proto::keys::{KEY_SPECS, KeySpec, Party};

const README: &str = include_str!("../README.md");
const BEGIN: &str = "<!-- key-table:begin -->";
const END: &str = "<!-- key-table:end -->";

fn render(spec: &KeySpec) -> Vec<String> {
    let payload = if spec.payloads.is_empty() {
        "none (liveliness token)".to_owned()
    } else {
        spec.payloads
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (rel, cc, prio) = match spec.qos {
        Some(q) => (
            format!("{:?}", q.reliability),
            format!("{:?}", q.congestion),
            format!("{:?}", q.priority),
        ),
        None => ("-".to_owned(), "-".to_owned(), "-".to_owned()),
    };
    let parties = |ps: &[Party]| {
        if ps.is_empty() {
            "none".to_owned()
        } else {
            ps.iter()
                .map(|p| p.describe())
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    vec![
        spec.pattern.to_owned(),
        spec.access.describe().to_owned(),
        parties(spec.publishers),
        parties(spec.subscribers),
        spec.rate.to_owned(),
        payload,
        rel,
        cc,
        prio,
    ]
}

fn expected_table() -> String {
    let mut out = String::from(
        "| key | access | publishers | subscribers | rate | payload | reliability | congestion | priority |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for spec in KEY_SPECS {
        let cells = render(spec);
        out.push_str(&format!(
            "| `{}` | {} |\n",
            cells[0],
            cells[1..].join(" | ")
        ));
    }
    out
}

#[test]
fn readme_key_table_matches_the_keys_module() {
    let start = README
        .find(BEGIN)
        .expect("README has the key-table begin marker")
        + BEGIN.len();
    let end = README
        .find(END)
        .expect("README has the key-table end marker");
    let rows: Vec<Vec<String>> = README[start..end]
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with('|'))
        .skip(2) // header and separator
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().trim_matches('`').to_owned())
                .collect()
        })
        .collect();
    let want: Vec<Vec<String>> = KEY_SPECS.iter().map(render).collect();
    assert!(
        rows == want,
        "README key table is out of date; expected:\n\n{}",
        expected_table()
    );
}
