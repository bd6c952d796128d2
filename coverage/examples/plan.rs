//! Plans a map with every method and prints the figures:
//! `cargo run --release -p cairn-coverage --example plan -- MAP [TOOL_WIDTH] [RESOLUTION]`.

use std::time::Instant;

use cairn_coverage::{CoverConfig, Method, Planner, region::largest_region_start};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: plan MAP [TOOL_WIDTH] [RESOLUTION]")?;
    let width: f64 = args.get(2).map_or(Ok(0.3), |s| s.parse())?;
    let res: Option<f64> = args.get(3).map(|s| s.parse()).transpose()?;
    let map = cairn_core::mapio::load_map(std::path::Path::new(path), res)?;
    let cfg = CoverConfig {
        tool_width: width,
        ..Default::default()
    };
    let start = largest_region_start(&map.grid, cfg.robot_radius + cfg.clearance)?;
    let t = Instant::now();
    let planner = Planner::new(&map.grid, cfg, &[start])?;
    println!("prepare {:.3} s", t.elapsed().as_secs_f64());
    for m in Method::ALL {
        let t = Instant::now();
        let plan = planner.plan(m)?;
        let dt = t.elapsed().as_secs_f64();
        let mt = planner.metrics(&[&plan.single.points]);
        let sweep_len: f64 = plan
            .single
            .points
            .windows(2)
            .zip(&plan.single.sweep)
            .filter(|(_, s)| **s)
            .map(|(w, _)| cairn_coverage::metrics::length(w))
            .sum();
        let mut legs: Vec<f64> = Vec::new();
        let mut cur = 0.0;
        for (w, sw) in plan.single.points.windows(2).zip(&plan.single.sweep) {
            if *sw {
                if cur > 0.0 {
                    legs.push(cur);
                    cur = 0.0;
                }
            } else {
                cur += cairn_coverage::metrics::length(w);
            }
        }
        legs.sort_by(|a, b| b.total_cmp(a));
        println!(
            "  transit legs {} top {:?}",
            legs.len(),
            &legs[..legs.len().min(12)]
                .iter()
                .map(|x| (x * 10.0).round() / 10.0)
                .collect::<Vec<_>>()
        );
        println!(
            "  sweep {:.1} m transit {:.1} m cells {}",
            sweep_len,
            mt.length_m - sweep_len,
            plan.cells.len()
        );
        if let Ok(dir) = std::env::var("PLAN_PNG") {
            let g = planner.region().tool_area.geometry();
            let counts = cairn_coverage::metrics::passes(g, &[&plan.single.points], width);
            let (w, h) = (g.width as usize, g.height as usize);
            let mut px = vec![0u8; w * h * 3];
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    let o = ((h - 1 - y) * w + x) * 3;
                    let a = planner.region().tool_area.data()[i];
                    let c = match (a, counts[i]) {
                        (false, _) => {
                            if map.grid.data()[i] == cairn_core::Cell::Free {
                                [200, 200, 200]
                            } else {
                                [60, 60, 60]
                            }
                        }
                        (true, 0) => [255, 0, 0],
                        (true, 1) => [150, 230, 150],
                        _ => [80, 80, 255],
                    };
                    px[o..o + 3].copy_from_slice(&c);
                }
            }
            for (k, c) in plan.cells.iter().enumerate() {
                let col = [
                    (k * 97 % 200 + 55) as u8,
                    (k * 57 % 200 + 55) as u8,
                    (k * 31 % 200 + 55) as u8,
                ];
                for &[line, a, b] in &c.runs {
                    for v in a..=b {
                        let (x, y) = match plan.axis {
                            cairn_coverage::Axis::X => (line, v),
                            cairn_coverage::Axis::Y => (v, line),
                        };
                        if std::env::var("CELLS").is_ok() {
                            let o = ((h - 1 - y as usize) * w + x as usize) * 3;
                            px[o..o + 3].copy_from_slice(&col);
                        }
                    }
                }
            }
            for p in &plan.single.points {
                let (x, y) = g.world_to_cell(p[0], p[1]);
                let o = ((h - 1 - y as usize) * w + x as usize) * 3;
                px[o..o + 3].copy_from_slice(&[0, 0, 0]);
            }
            let k = 3;
            let mut big = vec![0u8; w * h * 9 * 3];
            for y in 0..h * k {
                for x in 0..w * k {
                    let o = ((y / k) * w + x / k) * 3;
                    let d = (y * w * k + x) * 3;
                    big[d..d + 3].copy_from_slice(&px[o..o + 3]);
                }
            }
            let png = cairn_core::mapio::encode_png(&big, (w * k) as u32, (h * k) as u32, 3)?;
            std::fs::write(format!("{dir}/{}.png", m.name()), png)?;
        }
        println!(
            "{:14} axis {:?} swept {:.4} len/(A/W) {:.3} redundancy {:.3} turns {} len {:.1} m graph {:?} {:.3} s",
            m.name(),
            plan.axis,
            mt.swept_fraction,
            mt.length_ratio,
            mt.redundancy,
            mt.turns,
            mt.length_m,
            plan.graph,
            dt
        );
    }
    Ok(())
}
