//! `arm8r simulate`: one scenario offline.

use std::io::Write;
use std::path::{Path, PathBuf};

use arm8r::{
    resolve_urdf, simulate, write_gif, write_svg, ArmModel, Error, ParamValue, Params, Pipeline,
    RunPicture, Scenario, SimOptions, SimRun,
};

use super::{parse_list, List};

#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// ROS 2 parameter file (e.g. config/seed_tprr.yaml); defaults are the study's values.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Controller: tprr, tprr_sr, apf or qp.
    #[arg(long)]
    controller: Option<String>,
    /// Goal X,Y [m].
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    goal: Option<List>,
    /// Obstacle X,Y[,R] [m] (repeatable; replaces the configured ones).
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    obstacle: Vec<List>,
    /// Start configuration in degrees, comma-separated.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    q0: Option<List>,
    /// Goal tolerance [m].
    #[arg(long)]
    eps: Option<f64>,
    /// Step budget.
    #[arg(long)]
    max_steps: Option<i64>,
    /// Write one row per step.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the summary as one JSON object.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Draw the run (arm poses, path, goal, obstacles).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Animate the run.
    #[arg(long)]
    gif: Option<PathBuf>,
}

/// The arm of the URDF a parameter table names (see [`resolve_urdf`]).
pub fn arm_for(params: &Params) -> Result<ArmModel, Error> {
    resolve_urdf(&params.settings().node.urdf)?.arm()
}

fn overrides(a: &SimulateArgs) -> Vec<(String, ParamValue)> {
    let mut out = Vec::new();
    if let Some(c) = &a.controller {
        out.push(("controller".into(), ParamValue::String(c.clone())));
    }
    if let Some(g) = &a.goal {
        out.push(("goal".into(), ParamValue::DoubleArray(g.0.clone())));
    }
    if !a.obstacle.is_empty() {
        let mut flat = Vec::new();
        for List(o) in &a.obstacle {
            flat.extend_from_slice(o);
            if o.len() == 2 {
                flat.push(0.0);
            }
        }
        out.push(("obstacles".into(), ParamValue::DoubleArray(flat)));
    }
    if let Some(q) = &a.q0 {
        let rad = q.0.iter().map(|d| d.to_radians()).collect();
        out.push(("initial_positions".into(), ParamValue::DoubleArray(rad)));
    }
    if let Some(e) = a.eps {
        out.push(("eps".into(), ParamValue::Double(e)));
    }
    if let Some(m) = a.max_steps {
        out.push(("max_steps".into(), ParamValue::Integer(m)));
    }
    out
}

pub fn run(a: SimulateArgs) -> Result<(), Error> {
    let mut params = match &a.config {
        Some(p) => Params::from_yaml_file(p)?,
        None => Params::new(),
    };
    for List(o) in &a.obstacle {
        if !(o.len() == 2 || o.len() == 3) {
            return Err(Error::input(
                "--obstacle",
                format!("expected X,Y or X,Y,R, got {o:?}"),
            ));
        }
    }
    params.set_many(overrides(&a))?;
    let arm = arm_for(&params)?;
    let s = params.settings();
    let scenario = Scenario::from_settings(&arm, s)?;
    if scenario.goal_out_of_reach(&arm) {
        eprintln!(
            "arm8r: warning: goal [{}, {}] is outside the arm's reach ({} m); the arm will stretch toward it",
            s.goal.x,
            s.goal.y,
            arm.reach()
        );
    }
    let mut pipeline = Pipeline::new(&arm, &s.pipeline)?;
    let record = a.csv.is_some() || a.svg.is_some() || a.gif.is_some();
    let run = simulate(
        &arm,
        &mut pipeline,
        &scenario,
        SimOptions::from_settings(s, record),
    );
    print_summary(&run);
    if let Some(p) = &a.json {
        let text = serde_json::to_string_pretty(&run.summary)
            .map_err(|e| Error::file(p.display().to_string(), e))?;
        std::fs::write(p, text + "\n").map_err(|e| Error::file(p.display().to_string(), e))?;
    }
    if let Some(p) = &a.csv {
        write_csv(p, &run)?;
    }
    let title = format!(
        "{}: {} in {} steps",
        run.summary.controller,
        if run.summary.converged {
            "converged"
        } else {
            "not converged"
        },
        run.summary.steps
    );
    let pic = RunPicture {
        arm: &arm,
        trajectory: &run.trajectory,
        goal: scenario.goal,
        obstacles: &scenario.obstacles,
        title,
    };
    if let Some(p) = &a.svg {
        write_svg(p, &pic, 12)?;
    }
    if let Some(p) = &a.gif {
        write_gif(p, &pic, run.trajectory.len().min(300), 480)?;
    }
    Ok(())
}

fn print_summary(run: &SimRun) {
    let s = &run.summary;
    println!("controller        {}", s.controller);
    println!("converged         {}", s.converged);
    println!("steps             {}", s.steps);
    println!("simulated time    {:.3} s", s.sim_time);
    println!("final error       {:.3e} m", s.final_error);
    println!("min clearance     {:.4} m", s.min_clearance);
    println!("final clearance   {:.4} m", s.final_clearance);
    println!("largest ‖Δq‖      {:.4e} rad", s.max_dq_norm);
    println!("largest |Δq_i|    {:.4e} rad", s.max_joint_step);
    println!("mean step cost    {:.2} µs", s.mean_step_us);
    if s.goal_out_of_reach {
        println!("note              goal outside the arm's reach");
    }
}

fn write_csv(path: &Path, run: &SimRun) -> Result<(), Error> {
    let shown = path.display().to_string();
    let file = std::fs::File::create(path).map_err(|e| Error::file(&shown, e))?;
    let mut w = std::io::BufWriter::new(file);
    let n = run.records.first().map_or(0, |r| r.q.len());
    let mut header = String::from("step,t");
    for i in 1..=n {
        header.push_str(&format!(",q{i}"));
    }
    header.push_str(",ee_x,ee_y,cp_x,cp_y,clearance,error");
    let io = |e: std::io::Error| Error::file(&shown, e);
    writeln!(w, "{header}").map_err(io)?;
    for r in &run.records {
        let mut line = format!("{},{}", r.step, r.t);
        for q in &r.q {
            line.push_str(&format!(",{q}"));
        }
        let num = |v: f64| {
            if v.is_finite() {
                v.to_string()
            } else {
                String::new()
            }
        };
        line.push_str(&format!(
            ",{},{},{},{},{},{}",
            r.ee.x,
            r.ee.y,
            num(r.cp.x),
            num(r.cp.y),
            num(r.clearance),
            r.error
        ));
        writeln!(w, "{line}").map_err(io)?;
    }
    w.flush().map_err(io)
}
