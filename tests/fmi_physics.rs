//! The physics through the C ABI: docs/model.md's examples checked against its reference numbers, its
//! formulas (energy, momentum, B) and an independent RK2 written from its equations; the
//! controller's law; divergence (figure 8); the finite horizon; several instances and threads.

mod common;
use common::*;

const ALL_REAL_OUTPUTS: [&str; 10] = [
    "x",
    "x_dot",
    "theta",
    "theta_dot",
    "F",
    "E",
    "K_x",
    "K_x_dot",
    "K_theta",
    "K_theta_dot",
];

fn norm(k: &[f64; 4]) -> f64 {
    k.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[test]
fn example_1_conserves_energy_and_swings_through_the_bottom() {
    let fmu = Fmu::new(Model::InvertedPendulum);
    fmu.initialize_at(0.0, Some(10.0));
    let e0 = 0.2 * 10.0 * 0.3 * 0.1f64.cos(); // m g l cos(theta0), at rest
    assert_rel(fmu.get("E"), e0, 1e-12, "E(0)");
    let (mut drift, mut momentum, mut min_cos, mut max_theta) = (0.0f64, 0.0f64, 1.0f64, 0.0f64);
    let mut reference = [0.0, 0.0, 0.1, 0.0];
    let mut t = 0.0;
    for i in 0..1000 {
        assert_eq!(fmu.do_step(t, 0.01), fmi2OK);
        t += 0.01;
        let w = fmu.state();
        let e = fmu.get("E");
        assert_rel(e, PAPER.energy(&w), 1e-12, "E vs docs/model.md's formula");
        drift = drift.max((e - e0).abs());
        momentum = momentum.max(PAPER.momentum(&w).abs());
        min_cos = min_cos.min(w[2].cos());
        max_theta = max_theta.max(w[2]);
        reference = PAPER.simulate(reference, 0.001, 10, &|_| 0.0);
        if i % 100 == 99 {
            for j in 0..4 {
                assert_close(
                    w[j],
                    reference[j],
                    1e-8,
                    &format!("example 1 vs reference RK2 at t = {t}, w[{j}]"),
                );
            }
        }
    }
    // docs/model.md: drift about 1e-5 at h = 1e-3 over 10 s (measured 9.0e-6).
    assert!(drift < 3e-5, "energy drift {drift:e}");
    assert!(
        drift > 0.0,
        "RK2 does not conserve E exactly; a zero drift means E is not computed from the state"
    );
    // Horizontal momentum (0 at the start) is conserved with F = b = 0, up to RK2's error
    // (measured 3.6e-6).
    assert!(momentum < 1.1e-5, "horizontal momentum {momentum:e}");
    // It falls, swings through the bottom (theta = pi) and up the other side.
    assert!(
        min_cos < -0.99,
        "never passed the bottom: min cos(theta) = {min_cos}"
    );
    assert!(
        max_theta > std::f64::consts::PI + 1.0,
        "max theta = {max_theta}"
    );
}

#[test]
fn example_2_pivot_friction_decays_to_hanging_down() {
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.set("c", 0.1), fmi2OK);
    fmu.initialize();
    let mut t = 0.0;
    let mut e_previous = fmu.get("E");
    for _ in 0..1000 {
        assert_eq!(fmu.do_step(t, 0.01), fmi2OK);
        t += 0.01;
        let e = fmu.get("E");
        // dE/dt = -c theta_dot^2 <= 0.
        assert!(
            e <= e_previous + 1e-9,
            "E rose from {e_previous} to {e} at t = {t}"
        );
        e_previous = e;
    }
    let w = fmu.state();
    assert!(
        (w[2].cos() + 1.0).abs() < 1e-3,
        "theta -> pi: theta = {}",
        w[2]
    );
    assert!(w[3].abs() < 1e-2 && w[1].abs() < 1e-2, "at rest: {w:?}");
    // Hanging at rest: E = m g l cos(pi) = -0.6.
    assert_close(fmu.get("E"), -0.6, 1e-3, "E hanging at rest");
}

#[test]
fn example_4_balances_with_modelmd_gain() {
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    fmu.initialize_at(0.0, Some(10.0));
    let k = fmu.gain();
    for i in 0..4 {
        assert_rel(k[i], K_EXAMPLE_4[i], 1e-5, &format!("example 4 K[{i}]"));
    }
    // The control evaluated at every RK2 stage (the paper's continuous feedback), against the
    // reference RK2 with docs/model.md's (rounded to 7 digits) gain, after 2 s: the rounding alone
    // makes 4.7e-7 (measured, w[1]).
    let t = fmu.run(0.0, 0.01, 200);
    let law = |w: &[f64; 4]| lqr_force(&K_EXAMPLE_4, w);
    let reference = PAPER.simulate([-2.0, 2.0, 1.0, 0.0], 0.001, 2000, &law);
    let w = fmu.state();
    for j in 0..4 {
        assert_close(
            w[j],
            reference[j],
            1.5e-6,
            &format!("example 4 at t = 2 vs reference, w[{j}]"),
        );
    }
    // A control held over each RK2 substep (zero-order hold) would differ visibly: the check
    // above can tell the two apart.
    let mut held = [-2.0, 2.0, 1.0, 0.0];
    for _ in 0..2000 {
        let force = law(&held);
        held = PAPER.rk2_step(&held, 0.001, &|_| force);
    }
    assert!(
        (0..4).any(|j| (held[j] - reference[j]).abs() > 1e-3),
        "ZOH {held:?} vs stage-wise {reference:?}"
    );
    fmu.run(t, 0.01, 800);
    let w = fmu.state();
    assert!(
        w[0].abs() < 1e-2 && w[2].abs() < 1e-3,
        "balanced and back at x = 0 at t = 10: {w:?}"
    );
    assert!(
        w[1].abs() < 1e-2 && w[3].abs() < 1e-2,
        "at rest at t = 10: {w:?}"
    );
    assert_rel(fmu.get("F"), lqr_force(&k, &w), 1e-9, "F = -K w at t = 10");
    assert_rel(fmu.get("E"), PAPER.energy(&w), 1e-12, "E output");
    assert_eq!(fmu.terminate(), fmi2OK);
}

#[test]
fn example_3_gain_and_drifting_cart() {
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    let m = fmu.model;
    assert_eq!(fmu.set_reals(&[(m.vr("q_x"), 0.0)]), fmi2OK);
    assert_eq!(fmu.set_state([0.0, 0.0, 0.5, 0.0]), fmi2OK);
    fmu.initialize_at(0.0, Some(10.0));
    let k = fmu.gain();
    assert!(k[0].abs() < 1e-6, "K_x = {} with q_x = 0", k[0]);
    for i in 1..4 {
        assert_rel(k[i], K_EXAMPLE_3[i], 1e-5, &format!("example 3 K[{i}]"));
    }
    fmu.run(0.0, 0.01, 1000);
    let w = fmu.state();
    assert!(w[2].abs() < 1e-3 && w[3].abs() < 1e-3, "balanced: {w:?}");
    assert!(w[1].abs() < 1e-3, "the cart drifts to a stop: {w:?}");
    let reference = PAPER.simulate([0.0, 0.0, 0.5, 0.0], 0.001, 10_000, &|w| {
        lqr_force(&K_EXAMPLE_3, w)
    });
    // docs/model.md's gain is rounded to 7 digits: 4.6e-7 (measured) from the rounding alone.
    assert_close(
        w[0],
        reference[0],
        1.5e-6,
        "where the cart stops vs reference",
    );
    assert!(
        w[0] > 0.5,
        "the cart did drift (the position is not weighted): x = {}",
        w[0]
    );
}

#[test]
fn controller_output_is_minus_k_times_error() {
    let fmu = Fmu::new(Model::LqrController);
    let m = fmu.model;
    let w = [0.3, -0.2, 0.05, 0.1];
    let x_ref = 0.5;
    let inputs = |w: [f64; 4], x_ref: f64| {
        vec![
            (m.vr("x"), w[0]),
            (m.vr("x_dot"), w[1]),
            (m.vr("theta"), w[2]),
            (m.vr("theta_dot"), w[3]),
            (m.vr("x_ref"), x_ref),
        ]
    };
    assert_eq!(fmu.setup(0.0, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    assert_eq!(fmu.set_reals(&inputs(w, x_ref)), fmi2OK);
    let error = |w: [f64; 4], x_ref: f64| [w[0] - x_ref, w[1], w[2], w[3]];
    assert_rel(
        fmu.get("F"),
        lqr_force(&K_EXAMPLE_4, &error(w, x_ref)),
        1e-5,
        "F in Initialization Mode",
    );
    assert_eq!(fmu.exit_init(), fmi2OK);
    // After fmi2DoStep(t, H): the value at t + H for the held inputs (constant gain: the same).
    assert_eq!(fmu.do_step(0.0, 0.01), fmi2OK);
    assert_rel(
        fmu.get("F"),
        lqr_force(&K_EXAMPLE_4, &error(w, x_ref)),
        1e-5,
        "F after a step",
    );
    let w2 = [-1.0, 0.5, -0.2, 0.3];
    assert_eq!(fmu.set_reals(&inputs(w2, -0.25)), fmi2OK);
    assert_eq!(fmu.do_step(0.01, 0.01), fmi2OK);
    assert_rel(
        fmu.get("F"),
        lqr_force(&K_EXAMPLE_4, &error(w2, -0.25)),
        1e-5,
        "F for new inputs",
    );
    let k = fmu.gain();
    for i in 0..4 {
        assert_rel(k[i], K_EXAMPLE_4[i], 1e-5, &format!("K[{i}]"));
    }
    // Zero error, zero force.
    assert_eq!(fmu.set_reals(&inputs([0.7, 0.0, 0.0, 0.0], 0.7)), fmi2OK);
    assert_eq!(fmu.do_step(0.02, 0.01), fmi2OK);
    assert_eq!(fmu.get("F"), 0.0);

    // Example 3's weights give example 3's gain.
    let fmu = Fmu::new(Model::LqrController);
    assert_eq!(fmu.set("q_x", 0.0), fmi2OK);
    assert_eq!(fmu.set_reals(&inputs(w, 0.0)), fmi2OK);
    fmu.initialize();
    let k = fmu.gain();
    assert!(k[0].abs() < 1e-6);
    for i in 1..4 {
        assert_rel(k[i], K_EXAMPLE_3[i], 1e-5, &format!("example 3 K[{i}]"));
    }
    assert_rel(
        fmu.get("F"),
        lqr_force(&K_EXAMPLE_3, &w),
        1e-5,
        "example 3 F",
    );
}

/// The infinite-horizon gain for other weights and a plant with friction, against the reference
/// Riccati sweep run long enough to converge (docs/model.md: P(t) tends to the stabilising solution),
/// and the exact property K_x = -sqrt(q_x / r) (the (1,1) entry of the algebraic Riccati equation,
/// since A's first column is zero).
#[test]
fn infinite_horizon_gain_for_other_designs() {
    let designs: [([f64; 4], f64, f64, f64); 5] = [
        ([1.0, 1.0, 1.0, 1.0], 0.1, 0.0, 0.0),
        ([10.0, 1.0, 100.0, 1.0], 1.0, 0.0, 0.0),
        ([1.0, 0.0, 5.0, 0.0], 2.0, 0.0, 0.0),
        ([1.0, 1.0, 1.0, 1.0], 1.0, 0.1, 0.2),
        ([4.0, 2.0, 3.0, 0.5], 0.5, 0.02, 0.5),
    ];
    for (q, r, c, b) in designs {
        let plant = Plant { c, b, ..PAPER };
        let fmu = Fmu::new(Model::LqrController);
        let m = fmu.model;
        assert_eq!(
            fmu.set_reals(&[
                (m.vr("q_x"), q[0]),
                (m.vr("q_x_dot"), q[1]),
                (m.vr("q_theta"), q[2]),
                (m.vr("q_theta_dot"), q[3]),
                (m.vr("r"), r),
                (m.vr("c"), c),
                (m.vr("b"), b),
            ]),
            fmi2OK
        );
        fmu.initialize();
        let k = fmu.gain();
        let what = format!("Q = {q:?}, r = {r}, c = {c}, b = {b}");
        assert_rel(
            k[0],
            -(q[0] / r).sqrt(),
            1e-9,
            &format!("{what}: K_x = -sqrt(q_x / r)"),
        );
        let long = reference_gain_table(&plant, q, r, 0.0, 40.0, 1e-3);
        let longer = reference_gain_table(&plant, q, r, 0.0, 50.0, 1e-3);
        for j in 0..4 {
            assert_rel(
                long[0][j],
                longer[0][j],
                1e-9,
                &format!("{what}: the reference sweep converged, K[{j}]"),
            );
            assert_rel(
                k[j],
                long[0][j],
                1e-6,
                &format!("{what}: K[{j}] vs the converged reference sweep"),
            );
        }
    }
}

/// InvertedPendulum + LqrController co-simulated (Gauss-Seidel: controller first) approach the
/// closed-loop FMU as the communication step shrinks.
#[test]
fn co_simulation_converges_to_the_closed_loop() {
    let closed = Fmu::new(Model::InvertedPendulumLqr);
    closed.initialize();
    closed.run(0.0, 0.01, 200);
    let target = closed.state();
    let cosim = |big_h: f64, n: usize| {
        let plant = Fmu::new(Model::InvertedPendulum);
        let controller = Fmu::new(Model::LqrController);
        let p = plant.model;
        let c = controller.model;
        assert_eq!(
            plant.set_reals(&[
                (p.vr("x"), -2.0),
                (p.vr("x_dot"), 2.0),
                (p.vr("theta"), 1.0),
                (p.vr("theta_dot"), 0.0)
            ]),
            fmi2OK
        );
        plant.initialize();
        controller.initialize();
        let names = ["x", "x_dot", "theta", "theta_dot"];
        let mut t = 0.0;
        for _ in 0..n {
            let w = plant.state();
            let pairs: Vec<(u32, f64)> = names
                .iter()
                .zip(w)
                .map(|(name, v)| (c.vr(name), v))
                .collect();
            assert_eq!(controller.set_reals(&pairs), fmi2OK);
            assert_eq!(controller.do_step(t, big_h), fmi2OK);
            assert_eq!(plant.set("F", controller.get("F")), fmi2OK);
            assert_eq!(plant.do_step(t, big_h), fmi2OK);
            t += big_h;
        }
        let w = plant.state();
        (0..4).map(|j| (w[j] - target[j]).abs()).fold(0.0, f64::max)
    };
    let coarse = cosim(0.02, 100);
    let fine = cosim(0.002, 1000);
    assert!(
        fine < 0.2 * coarse,
        "error {fine:e} at H = 0.002 vs {coarse:e} at H = 0.02"
    );
    assert!(
        fine < 0.05,
        "H = 0.002 co-simulation is close to the closed loop: {fine:e}"
    );
}

#[test]
fn figure_8_diverges_with_discard() {
    let start = |fmu: &Fmu| {
        assert_eq!(fmu.set_state([0.0, 0.0, 1.5, 0.0]), fmi2OK);
        fmu.initialize_at(0.0, Some(10.0));
    };
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    start(&fmu);
    assert_eq!(fmu.boolean_status(fmi2Terminated), (fmi2OK, fmi2False));
    let h = 0.01;
    let mut t = 0.0;
    let mut failed_at = None;
    for _ in 0..1000 {
        let status = fmu.do_step(t, h);
        if status != fmi2OK {
            assert_eq!(
                status,
                fmi2Discard,
                "a diverging state ends the step with fmi2Discard: {:?}",
                fmu.records()
            );
            failed_at = Some(t);
            break;
        }
        t += h;
    }
    let t_fail = failed_at.expect("figure 8 must diverge before t = 10");
    assert_eq!(fmu.boolean_status(fmi2Terminated), (fmi2OK, fmi2True));
    let (status, last) = fmu.real_status(fmi2LastSuccessfulTime);
    assert_eq!(status, fmi2OK);
    assert!(last < 10.0, "last successful time {last}");
    assert!(
        last >= t_fail - 1e-12 && last < t_fail + h,
        "last successful time {last} within the failed step [{t_fail}, {})",
        t_fail + h
    );
    // The reference RK2 (docs/model.md gain) diverges before 10 s too. The exact instant is not
    // comparable: in the last tenths of a second the cart is at ~1e4 m, the pendulum spins at
    // ~1e3 rad/s and the explicit RK2 step itself goes unstable, so rounding decides when.
    let mut w: [f64; 4] = [0.0, 0.0, 1.5, 0.0];
    let mut t_ref = 0.0;
    while w.iter().all(|v| v.is_finite()) && t_ref < 10.0 {
        w = PAPER.rk2_step(&w, 0.001, &|w| lqr_force(&K_EXAMPLE_4, w));
        t_ref += 0.001;
    }
    assert!(t_ref < 10.0, "the reference diverges too");
    // The last finite state is a runaway, not a balanced pendulum.
    let w_last = fmu.state();
    assert!(
        w_last[0].abs() > 100.0,
        "the cart ran away before the failure: {w_last:?}"
    );
    // Every output holds a finite value, reported as OK.
    let vrs: Vec<u32> = ALL_REAL_OUTPUTS.iter().map(|n| fmu.model.vr(n)).collect();
    let (status, values) = fmu.get_reals(&vrs);
    assert_eq!(
        status,
        fmi2OK,
        "outputs readable after fmi2Discard: {:?}",
        fmu.records()
    );
    for (name, value) in ALL_REAL_OUTPUTS.iter().zip(&values) {
        assert!(
            value.is_finite(),
            "{name} = {value} after fmi2Discard (the outputs must hold the last finite state)"
        );
    }
    // The log says why, under logStatusDiscard.
    let discards = fmu.records_with(fmi2Discard);
    assert!(
        discards
            .iter()
            .any(|r| r.category == "logStatusDiscard" && r.message.contains("fmi2DoStep")),
        "{:?}",
        fmu.records()
    );
    assert!(
        fmu.records_with(fmi2Error).is_empty(),
        "{:?}",
        fmu.records()
    );
    // fmpy then terminates and frees the instance.
    assert_eq!(fmu.terminate(), fmi2OK, "{:?}", fmu.records());
    assert_eq!(fmu.boolean_status(fmi2Terminated), (fmi2OK, fmi2True));
    // Still readable in Terminated, and unchanged.
    let (status, after) = fmu.get_reals(&vrs);
    assert_eq!(status, fmi2OK);
    assert_eq!(after, values);
    drop(fmu);

    // A further step after fmi2Discard is not allowed (Step Failed). On the way, the first second
    // (before the motion turns chaotic) follows the reference RK2.
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    start(&fmu);
    let t = fmu.run(0.0, 0.1, 10);
    let reference = PAPER.simulate([0.0, 0.0, 1.5, 0.0], 0.001, 1000, &|w| {
        lqr_force(&K_EXAMPLE_4, w)
    });
    let w = fmu.state();
    for j in 0..4 {
        assert_close(
            w[j],
            reference[j],
            1e-4 * reference[j].abs().max(1.0),
            &format!("figure 8 at t = 1, w[{j}]"),
        );
    }
    let mut t = t;
    while fmu.do_step(t, 0.1) == fmi2OK {
        t += 0.1;
        assert!(t < 10.0);
    }
    assert_eq!(fmu.do_step(t, 0.1), fmi2Error);
    fmu.assert_error_logged("fmi2DoStep");
}

/// The plant alone pushed by an enormous force overflows too: the same Discard contract.
#[test]
fn plant_alone_discards_on_overflow() {
    let fmu = Fmu::new(Model::InvertedPendulum);
    assert_eq!(fmu.set("F", 1e300), fmi2OK);
    fmu.initialize();
    let mut t = 0.0;
    let mut status = fmi2OK;
    for _ in 0..100 {
        status = fmu.do_step(t, 0.01);
        if status != fmi2OK {
            break;
        }
        t += 0.01;
    }
    assert_eq!(status, fmi2Discard, "{:?}", fmu.records());
    assert_eq!(fmu.boolean_status(fmi2Terminated), (fmi2OK, fmi2True));
    let vrs: Vec<u32> = ["x", "x_dot", "theta", "theta_dot", "E"]
        .iter()
        .map(|n| fmu.model.vr(n))
        .collect();
    let (status, values) = fmu.get_reals(&vrs);
    assert_eq!(status, fmi2OK);
    assert!(
        values.iter().all(|v| v.is_finite()),
        "outputs after fmi2Discard: {values:?}"
    );
    assert_eq!(fmu.terminate(), fmi2OK);
}

// ----------------------------------------------------------------------------------------------
// The finite horizon.

fn finite_horizon_controller(terminal_weight: f64) -> Fmu {
    let fmu = Fmu::new(Model::LqrController);
    let m = fmu.model;
    assert_eq!(
        fmu.set_reals(&[
            (m.vr("horizon"), 10.0),
            (m.vr("h_riccati"), 0.001),
            (m.vr("terminal_weight"), terminal_weight)
        ]),
        fmi2OK
    );
    assert_eq!(
        fmu.set_reals(&[(m.vr("x"), 0.1), (m.vr("theta"), -0.05)]),
        fmi2OK
    );
    fmu
}

#[test]
fn finite_horizon_gain_schedule() {
    let infinite = Fmu::new(Model::LqrController);
    infinite.initialize();
    let k_inf = infinite.gain();

    let fmu = finite_horizon_controller(0.0);
    assert_eq!(fmu.setup(0.0, None), fmi2OK);
    assert_eq!(fmu.enter_init(), fmi2OK);
    let k0 = fmu.gain();
    for i in 0..4 {
        assert_rel(
            k0[i],
            k_inf[i],
            1e-6,
            &format!("K(0)[{i}] vs the infinite-horizon gain"),
        );
        assert_rel(
            k0[i],
            K_EXAMPLE_4[i],
            1e-6,
            &format!("K(0)[{i}] vs docs/model.md"),
        );
    }
    assert_eq!(fmu.exit_init(), fmi2OK);
    assert_eq!(fmu.gain(), k0);

    // Near T = 10 with P(T) = 0: P(T - s) = s Q + s^2/2 (A'Q + QA) + O(s^3), so
    // K(T - s) = B'P(T - s)/r (Q = I, r = 1) -> 0, computed here from docs/model.md's A and B.
    let a = PAPER.a_matrix();
    let b = PAPER.b_vector();
    let k_near_end = |s: f64| -> [f64; 4] {
        std::array::from_fn(|j| {
            (0..4)
                .map(|i| b[i] * (s * f64::from(i == j) + 0.5 * s * s * (a[j][i] + a[i][j])))
                .sum()
        })
    };
    let mut t = fmu.run(0.0, 0.01, 999); // t = 9.99
    let k_999 = fmu.gain();
    assert_eq!(fmu.do_step(t, 0.009), fmi2OK);
    t += 0.009; // 9.999
    let k_9999 = fmu.gain();
    let expected = k_near_end(10.0 - t);
    // Leading terms: 1.8e-3 (x_dot), 4.5e-3 (theta_dot), 7.7e-5 (theta); the neglected s^3 terms
    // are below 1e-6.
    for j in 0..4 {
        assert_close(
            k_9999[j],
            expected[j],
            2e-6,
            &format!("K(9.999)[{j}] vs the Taylor expansion"),
        );
    }
    // F = -K(t + H) w for the held inputs.
    assert_rel(
        fmu.get("F"),
        lqr_force(&k_9999, &[0.1, 0.0, -0.05, 0.0]),
        1e-12,
        "F with the scheduled gain",
    );
    assert_eq!(fmu.do_step(t, 10.0 - t), fmi2OK);
    let k_end = fmu.gain();
    assert!(
        norm(&k_end) < 1e-9,
        "K(T) = {k_end:?} with terminal_weight = 0"
    );
    assert!(
        norm(&k0) > norm(&k_999) && norm(&k_999) > norm(&k_9999) && norm(&k_9999) > norm(&k_end),
        "K -> 0 toward T"
    );
    assert!(
        fmu.records_with(fmi2Warning).is_empty(),
        "no warning up to T: {:?}",
        fmu.records()
    );

    // Beyond the horizon: the terminal gain is held and a warning is logged once.
    let mut t = 10.0;
    let mut statuses = Vec::new();
    for _ in 0..5 {
        statuses.push(fmu.do_step(t, 0.01));
        t += 0.01;
        assert!(norm(&fmu.gain()) < 1e-9, "terminal gain held");
    }
    assert!(
        statuses.iter().all(|s| *s == fmi2OK || *s == fmi2Warning),
        "{statuses:?}"
    );
    assert!(
        statuses[1..].iter().all(|s| *s == fmi2OK),
        "warned once only: {statuses:?}"
    );
    let warnings = fmu.records_with(fmi2Warning);
    assert_eq!(
        warnings.len(),
        1,
        "exactly one warning beyond the horizon: {:?}",
        fmu.records()
    );
    assert_eq!(warnings[0].category, "logStatusWarning");
    assert!(warnings[0].message.contains("fmi2DoStep"), "{warnings:?}");
}

#[test]
fn finite_horizon_terminal_weight_gives_b_transpose_q() {
    // P(T) = Q = I: K(T) = B'Q / r = B' = [0, 1.818182, 0, -4.545455] (docs/model.md).
    let fmu = finite_horizon_controller(1.0);
    fmu.initialize();
    assert_eq!(fmu.do_step(0.0, 10.0), fmi2OK);
    let k = fmu.gain();
    let b = PAPER.b_vector();
    assert_rel(b[1], 1.818182, 1e-6, "docs/model.md B[1]");
    assert_rel(b[3], -4.545455, 1e-6, "docs/model.md B[3]");
    for j in 0..4 {
        assert_close(
            k[j],
            b[j],
            1e-9 * b[j].abs().max(1.0),
            &format!("K(T)[{j}]"),
        );
    }
}

#[test]
fn finite_horizon_closed_loop() {
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    let m = fmu.model;
    assert_eq!(
        fmu.set_reals(&[(m.vr("horizon"), 10.0), (m.vr("h_riccati"), 0.001)]),
        fmi2OK
    );
    fmu.initialize();
    let k0 = fmu.gain();
    for i in 0..4 {
        assert_rel(
            k0[i],
            K_EXAMPLE_4[i],
            1e-6,
            &format!("closed loop K(0)[{i}]"),
        );
    }
    // Up to 3 s the finite-horizon gain is nearly the infinite one (example 4's motion, 5.4e-8
    // from it with docs/model.md's rounded gain), exactly the reference Riccati sweep's schedule: the
    // same scheme, measured 1.1e-15 (rounding); 1e-12 leaves room for another libm.
    let t = fmu.run(0.0, 0.01, 300);
    let table = reference_gain_table(&PAPER, [1.0; 4], 1.0, 0.0, 10.0, 0.001);
    let reference = scheduled_closed_loop(&table, 0.001, [-2.0, 2.0, 1.0, 0.0], 3000, true);
    let w = fmu.state();
    for j in 0..4 {
        assert_close(
            w[j],
            reference[j],
            1e-12,
            &format!("finite horizon, t = 3, w[{j}]"),
        );
    }
    let mut t = fmu.run(t, 0.01, 700);
    assert!(fmu.records_with(fmi2Warning).is_empty());
    let mut warned_steps = 0;
    for _ in 0..20 {
        let status = fmu.do_step(t, 0.01);
        assert!(status == fmi2OK || status == fmi2Warning, "{status}");
        warned_steps += usize::from(status == fmi2Warning);
        t += 0.01;
    }
    assert!(warned_steps <= 1);
    let warnings = fmu.records_with(fmi2Warning);
    assert_eq!(
        warnings.len(),
        1,
        "one warning beyond the horizon: {:?}",
        fmu.records()
    );
    assert_eq!(warnings[0].category, "logStatusWarning");
    assert!(norm(&fmu.gain()) < 1e-9, "terminal gain 0 held");
}

/// The reference closed loop under a gain schedule (`table` on a grid of `h`): `n` RK2 steps of
/// `h`, the gain interpolated linearly and evaluated at both stages, at the midpoint stage's own
/// time (`mid_time`) or, wrongly, at the step's.
fn scheduled_closed_loop(
    table: &[[f64; 4]],
    h: f64,
    w0: [f64; 4],
    n: usize,
    mid_time: bool,
) -> [f64; 4] {
    let rhs = |t: f64, w: &[f64; 4]| PAPER.rhs(w, lqr_force(&interpolate_gain(table, h, t), w));
    let mut w = w0;
    for i in 0..n {
        let t = i as f64 * h;
        let k1 = rhs(t, &w);
        let mid: [f64; 4] = std::array::from_fn(|j| w[j] + 0.5 * h * k1[j]);
        let k2 = rhs(if mid_time { t + 0.5 * h } else { t }, &mid);
        w = std::array::from_fn(|j| w[j] + h * k2[j]);
    }
    w
}

/// The closed loop with a short finite horizon, where K(t) changes a lot, against a reference:
/// the Riccati sweep and the closed-loop RK2 written from docs/model.md, with the time-varying gain
/// interpolated linearly and evaluated at both RK2 stages at their own times (t and t + dt/2).
#[test]
fn finite_horizon_closed_loop_matches_reference_riccati_and_rk2() {
    let horizon = 2.0;
    let h = 0.001;
    let table = reference_gain_table(&PAPER, [1.0; 4], 1.0, 0.0, horizon, h);
    // Sanity of the reference: a 10 s sweep converges to docs/model.md's example 4 gain.
    let long = reference_gain_table(&PAPER, [1.0; 4], 1.0, 0.0, 10.0, h);
    for j in 0..4 {
        assert_rel(
            long[0][j],
            K_EXAMPLE_4[j],
            1e-6,
            &format!("reference K(0)[{j}]"),
        );
    }
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    let m = fmu.model;
    assert_eq!(
        fmu.set_reals(&[(m.vr("horizon"), horizon), (m.vr("h_riccati"), h)]),
        fmi2OK
    );
    fmu.initialize();
    let k0 = fmu.gain();
    for j in 0..4 {
        assert_rel(
            k0[j],
            table[0][j],
            1e-9,
            &format!("K(0)[{j}] of a 2 s horizon"),
        );
    }
    let reference = scheduled_closed_loop(&table, h, [-2.0, 2.0, 1.0, 0.0], 1500, true);
    let wrong_stage_time = scheduled_closed_loop(&table, h, [-2.0, 2.0, 1.0, 0.0], 1500, false);
    fmu.run(0.0, 0.01, 150);
    let w = fmu.state();
    let k = fmu.gain();
    let k_ref = interpolate_gain(&table, h, 1.5);
    for j in 0..4 {
        assert_rel(k[j], k_ref[j], 1e-7, &format!("K(1.5)[{j}]"));
        assert_close(
            w[j],
            reference[j],
            1e-7,
            &format!("finite-horizon closed loop at t = 1.5, w[{j}]"),
        );
    }
    let separation = (0..4)
        .map(|j| (reference[j] - wrong_stage_time[j]).abs())
        .fold(0.0, f64::max);
    assert!(
        separation > 1e-6,
        "the check can tell the midpoint stage's time from the step's: {separation:e}"
    );
}

// ----------------------------------------------------------------------------------------------
// Several instances, several threads.

/// One run of `model` from a variant of its start values; returns every output (bit patterns).
fn run_variant(model: Model, variant: usize, steps: usize) -> Vec<u64> {
    let fmu = Fmu::new(model);
    configure(&fmu, variant);
    fmu.initialize();
    let mut out = Vec::new();
    let mut t = 0.0;
    for _ in 0..steps {
        assert_eq!(fmu.do_step(t, 0.01), fmi2OK, "{:?}", fmu.records());
        t += 0.01;
        out.extend(outputs(&fmu));
    }
    out
}

fn configure(fmu: &Fmu, variant: usize) {
    let v = variant as f64;
    let m = fmu.model;
    let status = match m {
        Model::InvertedPendulum => {
            fmu.set_reals(&[(m.vr("theta"), 0.1 + 0.05 * v), (m.vr("F"), 0.1 * v)])
        }
        Model::LqrController => fmu.set_reals(&[
            (m.vr("theta"), 0.1 * v),
            (m.vr("q_x"), 1.0 + v),
            (m.vr("horizon"), 5.0 * v),
        ]),
        Model::InvertedPendulumLqr => {
            fmu.set_reals(&[(m.vr("theta"), 0.3 + 0.1 * v), (m.vr("x_ref"), v)])
        }
        // Any other model: every exact start value moved by 5 % per variant.
        _ => {
            let moved: Vec<(u32, f64)> = m
                .variables()
                .iter()
                .filter(|x| x.initial == Some(Initial::Exact))
                .filter_map(|x| Some((x.value_reference, x.start_number()? * (1.0 + 0.05 * v))))
                .collect();
            fmu.set_reals(&moved)
        }
    };
    assert_eq!(status, fmi2OK);
}

fn outputs(fmu: &Fmu) -> Vec<u64> {
    let vrs: Vec<u32> = fmu
        .model
        .variables()
        .iter()
        .filter(|v| v.causality == Causality::Output && v.var_type == VarType::Real)
        .map(|v| v.value_reference)
        .collect();
    let (status, values) = fmu.get_reals(&vrs);
    assert_eq!(status, fmi2OK);
    values.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn several_instances_at_once_are_independent() {
    const STEPS: usize = 100;
    for model in MODELS {
        let solo: Vec<Vec<u64>> = (0..3).map(|v| run_variant(model, v, STEPS)).collect();
        assert_ne!(
            solo[0], solo[1],
            "{model:?}: the variants differ (else the test proves nothing)"
        );
        // Three instances alive at once, stepped in turn.
        let fmus: Vec<Fmu> = (0..3).map(|_| Fmu::new(model)).collect();
        for (v, fmu) in fmus.iter().enumerate() {
            configure(fmu, v);
            fmu.initialize();
        }
        let mut together = vec![Vec::new(); 3];
        let mut t = 0.0;
        for _ in 0..STEPS {
            for (v, fmu) in fmus.iter().enumerate() {
                assert_eq!(fmu.do_step(t, 0.01), fmi2OK);
                together[v].extend(outputs(fmu));
            }
            t += 0.01;
        }
        assert_eq!(
            together, solo,
            "{model:?}: interleaved instances must give the solo results"
        );
        // Freeing one leaves the others working.
        let mut fmus = fmus;
        fmus.remove(1);
        for fmu in &fmus {
            assert_eq!(fmu.do_step(t, 0.01), fmi2OK);
        }
    }
}

#[test]
fn instances_on_several_threads_give_identical_results() {
    const STEPS: usize = 200;
    let jobs: Vec<(Model, usize)> = MODELS
        .iter()
        .flat_map(|&m| (0..3).map(move |v| (m, v % 2)))
        .collect();
    let sequential: Vec<Vec<u64>> = jobs
        .iter()
        .map(|&(m, v)| run_variant(m, v, STEPS))
        .collect();
    for _round in 0..2 {
        let parallel: Vec<(Vec<u64>, Vec<Record>, String)> = std::thread::scope(|scope| {
            let handles: Vec<_> = jobs
                .iter()
                .map(|&(model, variant)| {
                    scope.spawn(move || {
                        let fmu = Fmu::new(model);
                        configure(&fmu, variant);
                        fmu.initialize();
                        let mut out = Vec::new();
                        let mut t = 0.0;
                        for _ in 0..STEPS {
                            assert_eq!(fmu.do_step(t, 0.01), fmi2OK);
                            t += 0.01;
                            out.extend(outputs(&fmu));
                        }
                        // One refused call per instance, logged to its own environment.
                        assert_eq!(fmu.do_step(t + 1.0, 0.01), fmi2Error);
                        (out, fmu.records(), fmu.name.clone())
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("thread"))
                .collect()
        });
        for (i, ((out, records, name), expected)) in parallel.iter().zip(&sequential).enumerate() {
            assert_eq!(out, expected, "job {i} ({:?}) on its own thread", jobs[i]);
            assert_eq!(records.len(), 1, "{name}: {records:?}");
            assert_eq!(records[0].instance, *name);
            assert_eq!(records[0].status, fmi2Error);
        }
    }
    assert!(stray_records().is_empty(), "{:?}", stray_records());
}

/// An instance may move between threads as long as its calls do not overlap (FMI 2.0: the FMU
/// need not be called from the thread that created it).
#[test]
fn an_instance_can_move_between_threads() {
    struct Moved(Fmu);
    // SAFETY: the instance is used by one thread at a time (each thread is joined before the next
    // starts); the FMU keeps no per-thread state between calls, and the log sink is an Arc<Mutex>.
    unsafe impl Send for Moved {}
    let expected = run_variant(Model::InvertedPendulumLqr, 1, 100);
    let fmu = Fmu::new(Model::InvertedPendulumLqr);
    configure(&fmu, 1);
    fmu.initialize();
    let mut moved = Moved(fmu);
    let mut out = Vec::new();
    for half in 0..2 {
        let (back, part) = std::thread::spawn(move || {
            let fmu = &moved.0;
            let mut part = Vec::new();
            for i in 0..50 {
                let t = (half * 50 + i) as f64 * 0.01;
                assert_eq!(fmu.do_step(t, 0.01), fmi2OK);
                part.extend(outputs(fmu));
            }
            (moved, part)
        })
        .join()
        .expect("thread");
        moved = back;
        out.extend(part);
    }
    // The master's time is i * 0.01 here, accumulated there: the same steps within rounding.
    let tolerance_ok = out.iter().zip(&expected).all(|(a, b)| {
        let (a, b) = (f64::from_bits(*a), f64::from_bits(*b));
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    });
    assert!(
        tolerance_ok && out.len() == expected.len(),
        "moved instance vs solo run"
    );
}
