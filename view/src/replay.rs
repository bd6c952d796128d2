//! Feeds a recording to the state at its recorded pace times a speed, with a clock tick every
//! recorded second (the coverage curve follows the recording's time, not the wall clock).

use std::time::Duration;

use tokio::sync::{mpsc, watch};
use tokio::time::Instant;

use crate::record::input_time;
use crate::state::Input;

/// The inputs of a recording with a [`Input::Tick`] at each whole recorded second after the
/// first input, and one after the last, in time order. Pure: what [`play`] sends.
pub(crate) fn with_ticks(inputs: Vec<Input>) -> Vec<Input> {
    let Some(t0) = inputs.first().map(input_time) else {
        return inputs;
    };
    let mut out = Vec::with_capacity(inputs.len() + inputs.len() / 16);
    let mut next = t0;
    for input in inputs {
        let t = input_time(&input);
        while next <= t {
            out.push(Input::Tick { time: next });
            next += 1.0;
        }
        out.push(input);
    }
    out.push(Input::Tick { time: next });
    out
}

/// Sends `inputs` (with ticks) to `tx`, each at `(its time − the first's) / speed` after the
/// start; stops early on `stop`. Waits for queue space: a file can be read at the state's pace.
pub(crate) async fn play(
    inputs: Vec<Input>,
    speed: f64,
    tx: mpsc::Sender<Input>,
    mut stop: watch::Receiver<bool>,
) {
    let inputs = with_ticks(inputs);
    let Some(t0) = inputs.first().map(input_time) else {
        tracing::info!("the recording is empty");
        return;
    };
    let start = Instant::now();
    for input in inputs {
        let offset = ((input_time(&input) - t0) / speed).max(0.0);
        let at = start + Duration::from_secs_f64(offset.min(1e9));
        tokio::select! {
            _ = tokio::time::sleep_until(at) => {}
            _ = stop.wait_for(|s| *s) => return,
        }
        if tx.send(input).await.is_err() {
            return;
        }
    }
    tracing::info!(
        "replay finished after {:.1} s",
        start.elapsed().as_secs_f64()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_fall_on_recorded_seconds() {
        let alive = |time| Input::Alive {
            key: "cairn/f/alive/robot/1".into(),
            alive: true,
            time,
        };
        let out = with_ticks(vec![alive(10.0), alive(10.5), alive(12.2)]);
        let ticks: Vec<f64> = out
            .iter()
            .filter_map(|i| match i {
                Input::Tick { time } => Some(*time),
                _ => None,
            })
            .collect();
        assert_eq!(ticks, vec![10.0, 11.0, 12.0, 13.0]);
        assert_eq!(out.len(), 7);
        let times: Vec<f64> = out.iter().map(input_time).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
        assert!(with_ticks(Vec::new()).is_empty());
    }
}
