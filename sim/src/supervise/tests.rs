//! The supervisor against small shell scripts standing in for daemons.

use super::*;

fn sh(script: &str) -> Spec {
    Spec {
        program: "/bin/sh".into(),
        args: vec!["-c".into(), script.into()],
        metrics_dir: None,
    }
}

fn logs(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("cairn-supervise-{tag}-{}", std::process::id()))
}

#[tokio::test]
async fn early_exits_stops_restarts_and_ready_lines() {
    let dir = logs("basic");
    let mut sup = Supervisor::new(&dir).unwrap();
    sup.spawn("quick", sh("exit 3")).unwrap();
    // `exec` so SIGINT reaches sleep itself, which dies of it (not a clean stop).
    sup.spawn(
        "sleeper",
        sh("echo 'CAIRN_READY {\"role\":\"agent\",\"robot\":7}'; exec sleep 30"),
    )
    .unwrap();
    let ready = sup.ready("sleeper", Duration::from_secs(10)).await.unwrap();
    assert_eq!(ready.robot, Some(7));
    let quick = sup.wait("quick").await.unwrap();
    assert_eq!(quick.ending, Ending::Early(quick.status().unwrap()));
    assert_eq!(quick.to_string(), "quick exited early with exit status: 3");
    assert!(
        sup.wait("quick").await.is_none(),
        "nothing left to wait for"
    );

    let old = sup
        .restart("sleeper", Duration::from_secs(5))
        .await
        .unwrap();
    let old = old.unwrap();
    assert!(matches!(old.ending, Ending::Stopped(_)) && !old.stopped_cleanly());
    assert_eq!(sup.incarnations("sleeper"), ["sleeper", "sleeper.r1"]);
    assert!(sup.log_path("sleeper.r1").is_file());
    assert_eq!(sup.kill("sleeper").await.as_deref(), Some("sleeper.r1"));
    assert!(!sup.is_running("sleeper"));
    assert_eq!(sup.exits().len(), 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn stop_all_signals_then_kills_at_the_deadline() {
    let dir = logs("stop");
    let mut sup = Supervisor::new(&dir).unwrap();
    // A clean daemon exits 0 on SIGINT, a stubborn one ignores it; each says it is ready
    // once its trap is set, so the signal cannot come before.
    let ready = "echo 'CAIRN_READY {\"role\":\"agent\"}'; while :; do sleep 0.05; done";
    sup.spawn("clean", sh(&format!("trap 'exit 0' INT; {ready}")))
        .unwrap();
    sup.spawn("stubborn", sh(&format!("trap '' INT; {ready}")))
        .unwrap();
    sup.spawn("gone", sh("exit 0")).unwrap();
    for name in ["clean", "stubborn"] {
        sup.ready(name, Duration::from_secs(10)).await.unwrap();
    }
    let exits = sup.stop_all(Duration::from_millis(700)).await;
    let names: Vec<&str> = exits.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["clean", "stubborn", "gone"]);
    assert!(exits[0].stopped_cleanly(), "{}", exits[0]);
    assert_eq!(exits[1].ending, Ending::Overdue(Duration::from_millis(700)));
    assert!(matches!(exits[2].ending, Ending::Early(s) if s.success()));
    assert!(exits[2].finish_problem().is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[tokio::test]
async fn ready_fails_when_the_process_dies_first() {
    let dir = logs("dies");
    let mut sup = Supervisor::new(&dir).unwrap();
    sup.spawn("dies", sh("echo not ready; exit 1")).unwrap();
    let e = sup
        .ready("dies", Duration::from_secs(10))
        .await
        .unwrap_err();
    assert!(e.to_string().contains("exited early"), "{e:#}");
    std::fs::remove_dir_all(&dir).unwrap();
}
