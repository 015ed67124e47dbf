//! How the guide's build time grows with the number of circles:
//! `cargo run --release --example guide_scale -- [n...]`.
use planner::guidance::{Circle, GuideMap};
use planner::Vec2;
use std::time::Instant;

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|s| s.parse().ok())
        .collect();
    // A deterministic spread over a field that grows with n (constant density).
    for n in sizes {
        let side = 100.0 * (n as f64 / 50.0).sqrt();
        let circles: Vec<Circle> = (0..n)
            .map(|i| {
                let a = (i as f64 * 0.618_033_988_75).fract();
                let b = (i as f64 * 0.754_877_666_25).fract();
                Circle {
                    center: Vec2::new(5.0 + a * (side - 10.0), 5.0 + b * (side - 10.0)),
                    radius: 2.0 + 3.0 * ((i as f64 * 0.5698).fract()),
                }
            })
            .collect();
        let t = Instant::now();
        let g = GuideMap::new(Vec2::new(side, side), circles);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let d = g
            .cost_to_go(Vec2::new(0.0, 0.0))
            .map(|x| x.distance_from(Vec2::new(0.0, 0.0)));
        println!("n {n:>5}: build {ms:.1} ms, distance {d:?}");
    }
}
