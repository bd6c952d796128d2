//! A secured fleet's router, as `cairn-coordinator fleet-init` sets it up: sessions without
//! credentials or with a wrong password are refused, and an identity's puts on keys that are not
//! its own never reach a subscriber (the router drops them), while its own keys work.
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::time::Duration;

use cairn_coordinator::config::CoordinatorFile;
use cairn_coordinator::fleet_init::IdentityFile;
use cairn_tests::bin;
use cairn_transport::ZenohSettings;
use zenoh::Wait;

fn fleet_init(dir: &std::path::Path, fleet: &str, endpoint: &str) {
    let out = Command::new(bin("cairn-coordinator"))
        .args([
            "fleet-init",
            "--fleet",
            fleet,
            "--robots",
            "4",
            "--endpoint",
            endpoint,
        ])
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Opens a client session with these settings, failing instead of waiting for the router.
async fn open(mut z: ZenohSettings) -> Result<zenoh::Session, String> {
    z.wait_for_router = false;
    cairn_transport::open(&z).await.map_err(|e| e.to_string())
}

async fn identity(dir: &std::path::Path, name: &str) -> zenoh::Session {
    let f = IdentityFile::load(&dir.join(name)).unwrap();
    open(f.zenoh).await.unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn identities_publish_only_their_own_keys() {
    let dir = std::env::temp_dir().join(format!("cairn-secure-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let port = cairn_sim::supervise::free_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let fleet = format!("sec{}", std::process::id());
    fleet_init(&dir, &fleet, &endpoint);
    let router_file = CoordinatorFile::load(&dir.join("coordinator.toml")).unwrap();
    let router = cairn_transport::open(&router_file.zenoh).await.unwrap();

    // No credentials, or a wrong password: refused.
    let anonymous = open(ZenohSettings::client(endpoint.clone())).await;
    assert!(
        anonymous.is_err(),
        "a session without credentials was let in"
    );
    let mut wrong = IdentityFile::load(&dir.join("agent-1.toml")).unwrap().zenoh;
    wrong.password = Some("not-the-password".into());
    assert!(open(wrong).await.is_err(), "a wrong password was let in");

    // Robot 1 listens on its own command key, the assignments and robot 3's bids.
    let robot1 = identity(&dir, "agent-1.toml").await;
    let driver1 = identity(&dir, "driver-1.toml").await;
    let robot3 = identity(&dir, "agent-3.toml").await;
    let key = |k: &str| format!("cairn/{fleet}/{k}");
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    for k in ["robot/1/cmd_vel", "coord/assignment", "robot/3/bid"] {
        let tx = tx.clone();
        driver1
            .declare_subscriber(key(k))
            .callback(move |s| {
                let _ = tx.send(s.key_expr().as_str().to_owned());
            })
            .background()
            .wait()
            .unwrap();
    }
    // The viewer listens to robot 1's odometry (a session's own puts reach its own
    // subscribers inside it, without the router: each listener here is another session).
    let viewer = identity(&dir, "viewer.toml").await;
    let (tx1, rx1) = std::sync::mpsc::channel::<String>();
    viewer
        .declare_subscriber(key("robot/1/odom"))
        .callback(move |s| {
            let _ = tx1.send(s.key_expr().as_str().to_owned());
        })
        .background()
        .wait()
        .unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;

    // Robot 3's identity forges robot 1's command and the coordinator's assignment, and
    // robot 3's agent publishes a bid of its own; robot 1's agent forges its own odometry.
    for _ in 0..5 {
        robot3.put(key("robot/1/cmd_vel"), vec![1u8]).await.unwrap();
        robot3
            .put(key("coord/assignment"), vec![2u8])
            .await
            .unwrap();
        robot3.put(key("robot/3/bid"), vec![3u8]).await.unwrap();
        robot1.put(key("robot/1/odom"), vec![4u8]).await.unwrap();
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    // The router forwards in order: once the bids are through, so would the forgeries be.
    tokio::time::sleep(Duration::from_millis(800)).await;
    let got: Vec<String> = rx.try_iter().collect();
    assert_eq!(got.len(), 5, "{got:?}");
    assert!(got.iter().all(|k| k.ends_with("robot/3/bid")), "{got:?}");
    assert_eq!(
        rx1.try_iter().count(),
        0,
        "an agent published its robot's odometry"
    );

    // The driver publishes its odometry; the viewer can listen but not publish.
    driver1.put(key("robot/1/odom"), vec![5u8]).await.unwrap();
    viewer.put(key("robot/3/bid"), vec![6u8]).await.unwrap();
    tokio::time::sleep(Duration::from_millis(800)).await;
    assert_eq!(
        rx1.try_iter().count(),
        1,
        "the driver's odometry did not arrive"
    );
    assert!(rx.try_iter().next().is_none(), "the viewer published a bid");

    for s in [robot1, driver1, robot3, viewer, router] {
        s.close().await.unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
