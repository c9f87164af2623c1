//! The closed loop's right-hand side through the layer traits (the path every
//! closed loop has; the fused kernel is a specialisation of it).

use paboc_observer::containment_error;
use paboc_plant::Dynamics;

use super::ClosedLoop;
use crate::SimError;

/// Masked (or plain) transmissions at (t, y): leaders M×l, followers N×l.
pub(super) fn transmissions(
    cl: &ClosedLoop,
    t: f64,
    y: &[f64],
    leaders_sent: &mut [f64],
    followers_sent: &mut [f64],
) -> Result<(), SimError> {
    let lay = &cl.layout;
    let l = lay.l;
    for (r, leader) in cl.leaders.iter().enumerate() {
        let x = &y[lay.leader_range(r)];
        let out = &mut leaders_sent[r * l..(r + 1) * l];
        match &leader.mask {
            Some(m) => m.obj.apply(t, x, 0.0, out)?,
            None => out.copy_from_slice(x),
        }
    }
    for (j, agent) in cl.agents.iter().enumerate() {
        let z = &y[lay.zeta_range(j)];
        let out = &mut followers_sent[j * l..(j + 1) * l];
        match &agent.spec.mask {
            Some(m) => m.obj.apply(t, z, y[lay.theta + j], out)?,
            None => out.copy_from_slice(z),
        }
    }
    Ok(())
}

/// Wraps a layer error with the follower's label.
fn at_follower(i: usize, e: impl Into<SimError>) -> SimError {
    SimError::Follower {
        follower: i + 1,
        source: Box::new(e.into()),
    }
}

/// ẏ = f(t, y) through the traits.
pub(super) fn rhs(cl: &mut ClosedLoop, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
    let t_attack = t.min(cl.attack_time_cap);
    let mut sc = std::mem::take(&mut cl.scratch);
    let res = rhs_with(cl, &mut sc, t, t_attack, y, dy);
    cl.scratch = sc;
    res
}

fn rhs_with(
    cl: &ClosedLoop,
    sc: &mut super::Scratch,
    t: f64,
    t_attack: f64,
    y: &[f64],
    dy: &mut [f64],
) -> Result<(), SimError> {
    let lay = &cl.layout;
    // Leaders: ẋ_r = S x_r.
    for r in 0..lay.n_leaders {
        cl.exo.derivative(
            t,
            &y[lay.leader_range(r)],
            &[],
            &mut dy[lay.leader_range(r)],
        );
    }
    transmissions(cl, t, y, &mut sc.leaders_sent, &mut sc.followers_sent)?;
    for (i, agent) in cl.agents.iter().enumerate() {
        let f = &agent.spec;
        let zeta = &y[lay.zeta_range(i)];
        let theta = y[lay.theta + i];
        let rho = y[lay.rho + i];
        let x = &y[lay.x_range(i)];
        let m = agent.m;

        // Observer layer.
        containment_error(
            &cl.graph,
            i,
            zeta,
            &sc.followers_sent,
            &sc.leaders_sent,
            &mut sc.xi,
        )
        .map_err(|e| at_follower(i, e))?;
        let gamma_o: &[f64] = match &agent.obs {
            Some(a) => {
                a.eval(t_attack, &mut sc.gamma_o);
                &sc.gamma_o
            }
            None => &[],
        };
        let (head, tail) = dy.split_at_mut(lay.theta);
        let dtheta = f
            .observer
            .derivative(zeta, theta, &sc.xi, gamma_o, &mut head[lay.zeta_range(i)])
            .map_err(|e| at_follower(i, e))?;
        tail[i] = dtheta;

        // Cyber-physical layer.
        let u = &mut sc.u[..m];
        let drho = f
            .controller
            .control(t, x, zeta, rho, u)
            .map_err(|e| at_follower(i, e))?;
        dy[lay.rho + i] = drho;

        // Plant, with the actuator attack added to the input.
        let v = &mut sc.v[..m];
        match &agent.act {
            Some(a) => {
                let ga = &mut sc.gamma_a[..m];
                a.eval(t_attack, ga);
                for ((v, u), g) in v.iter_mut().zip(u.iter()).zip(ga.iter()) {
                    *v = u + g;
                }
            }
            None => v.copy_from_slice(u),
        }
        let dx = &mut dy[lay.x_range(i)];
        f.plant.derivative(t, x, v, dx);
        if let Some((k, &value)) = dx.iter().enumerate().find(|(_, d)| !d.is_finite()) {
            return Err(at_follower(
                i,
                SimError::NonFiniteDerivative {
                    what: "plant derivative",
                    index: k,
                    value,
                    t,
                },
            ));
        }
    }
    Ok(())
}
