//! Renders a small run of the study's 8-joint arm as SVG and GIF.
//!
//! The run is a damped least-squares resolved-rate motion from the study's start pose
//! q0 = [90 90 -90 90 -90 90 -90 0]° to the goal (3, 1), with a point obstacle at
//! (0.9, 1.8) (drawn, not avoided: this is only a picture demo).
//!
//! ```text
//! cargo run --example render_demo -- [OUT_DIR]
//! ```

use std::path::PathBuf;

use arm8r::{
    forward_kinematics, tool_jacobian, write_gif, write_svg, ArmModel, ArmPose, Obstacle,
    RunPicture,
};
use nalgebra::{Matrix2, Matrix2xX, Vector2};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&out)?;

    let arm = ArmModel::uniform(8, 1.0, 1.5)?;
    let goal = Vector2::new(3.0, 1.0);
    let obstacles = [Obstacle::point(0.9, 1.8, 0.3)];
    let mut q: Vec<f64> = [90., 90., -90., 90., -90., 90., -90., 0.]
        .iter()
        .map(|d: &f64| d.to_radians())
        .collect();

    let mut pose = ArmPose::new(arm.dof());
    let mut jac = Matrix2xX::zeros(arm.dof());
    let mut trajectory = vec![q.clone()];
    for _ in 0..400 {
        forward_kinematics(&arm, &q, &mut pose);
        let err = goal - pose.tool();
        if err.norm() < 1e-3 {
            break;
        }
        // Step of at most 5 cm towards the goal, dq = Jᵀ (J Jᵀ + λ² I)⁻¹ dx.
        let dx = err * (0.05 / err.norm()).min(1.0);
        tool_jacobian(&pose, &mut jac);
        let jjt = &jac * jac.transpose() + Matrix2::identity() * 0.01;
        let dq = jac.transpose() * jjt.try_inverse().ok_or("singular")? * dx;
        q.iter_mut().zip(dq.iter()).for_each(|(q, d)| *q += d);
        trajectory.push(q.clone());
    }

    let pic = RunPicture {
        arm: &arm,
        trajectory: &trajectory,
        goal,
        obstacles: &obstacles,
        title: format!("demo: DLS resolved rate, {} steps", trajectory.len() - 1),
    };
    write_svg(&out.join("render_demo.svg"), &pic, 8)?;
    write_gif(&out.join("render_demo.gif"), &pic, 60, 400)?;
    println!(
        "wrote {0}/render_demo.svg and {0}/render_demo.gif",
        out.display()
    );
    Ok(())
}
