//! Runs the study's appendix TPRR scenario with the singularity-robust controller and draws
//! it as SVG and GIF: the library calls behind `arm8r simulate --svg --gif`.
//!
//! ```text
//! cargo run --release --example render_demo -- [OUT_DIR]     # default: the current dir
//! ```

use std::path::PathBuf;

use arm8r::{
    load_urdf, simulate, write_gif, write_svg, ParamValue, Params, Pipeline, RunPicture, Scenario,
    SimOptions,
};

fn main() -> Result<(), arm8r::Error> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    let root = env!("CARGO_MANIFEST_DIR");
    let arm = load_urdf(format!("{root}/urdf/arm8r.urdf"))?;
    let mut params =
        Params::from_yaml_file(&PathBuf::from(format!("{root}/config/seed_tprr.yaml")))?;
    params.set("controller", ParamValue::String("tprr_sr".into()))?;
    let s = params.settings();
    let scenario = Scenario::from_settings(&arm, s)?;
    let mut pipeline = Pipeline::new(&arm, &s.pipeline)?;
    let run = simulate(
        &arm,
        &mut pipeline,
        &scenario,
        SimOptions::from_settings(s, true),
    );
    let pic = RunPicture {
        arm: &arm,
        trajectory: &run.trajectory,
        goal: scenario.goal,
        obstacles: &scenario.obstacles,
        title: format!(
            "tprr_sr: {} steps, converged: {}",
            run.summary.steps, run.summary.converged
        ),
    };
    write_svg(&out.join("render_demo.svg"), &pic, 12)?;
    write_gif(
        &out.join("render_demo.gif"),
        &pic,
        run.trajectory.len().min(300),
        480,
    )?;
    println!("wrote {}/render_demo.svg and .gif", out.display());
    Ok(())
}
