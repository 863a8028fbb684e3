//! Known answers for the drive: closed forms, finite differences, phase placement, loops.

use super::*;
use approx::assert_relative_eq;

fn paper_drive(program: &str) -> PlateDrive {
    // The paper's Fig. 1: f = 92 Hz, a_max = 5 g.
    PlateDrive::new(
        92.0,
        Strength::AMaxG(5.0),
        DEFAULT_SUB_RATIO,
        DphiProgram::parse(program, None).unwrap(),
    )
    .unwrap()
}

#[test]
fn strength_conversions() {
    let d = paper_drive("const:0");
    assert_relative_eq!(d.gamma(), 5.0, max_relative = 1e-14);
    let a = 5.0 * STANDARD_GRAVITY / (2.0 * PI * 92.0f64).powi(2);
    assert_relative_eq!(d.amplitude_m, a, max_relative = 1e-14);
    // V_max at 5 g, 92 Hz: 0.0848 m/s (docs/physics.md, "The paper's setups").
    assert_relative_eq!(d.v_max_m_s(), 0.0848, epsilon = 5e-5);
    let v = Strength::VMaxMS(d.v_max_m_s()).amplitude_m(92.0).unwrap();
    assert_relative_eq!(v, a, max_relative = 1e-14);
    assert!(matches!(
        Strength::choose(Some(1e-4), Some(5.0), None, None),
        Err(DriveError::AmplitudeChoice { .. })
    ));
    assert!(Strength::choose(None, None, None, None).is_err());
    assert!(
        PlateDrive::new(
            0.0,
            Strength::AMaxG(5.0),
            0.01,
            DphiProgram::Const { phi_rad: 0.0 }
        )
        .is_err()
    );
    assert!(
        PlateDrive::new(
            f64::NAN,
            Strength::AMaxG(5.0),
            0.01,
            DphiProgram::Const { phi_rad: 0.0 }
        )
        .is_err()
    );
    assert!(Strength::AMaxG(-1.0).amplitude_m(50.0).is_err());
}

#[test]
fn closed_form_const_phase() {
    let d = paper_drive("const:0.7");
    let (a, w, r) = (d.amplitude_m, d.omega(), d.sub_ratio);
    for t in [0.0, 0.0013, 0.01, 0.3] {
        let th = w / 2.0 * t + 0.7;
        assert_relative_eq!(
            d.z(t),
            a * ((w * t).sin() + r * th.sin()),
            max_relative = 1e-12,
            epsilon = 1e-18
        );
        assert_relative_eq!(
            d.v(t),
            a * (w * (w * t).cos() + r * w / 2.0 * th.cos()),
            max_relative = 1e-12,
            epsilon = 1e-15
        );
        assert_relative_eq!(
            d.a(t),
            -a * (w * w * (w * t).sin() + r * w * w / 4.0 * th.sin()),
            max_relative = 1e-12,
            epsilon = 1e-12
        );
    }
}

/// v and a against central differences of z, for programs with dΔφ/dt ≠ 0 (sine, a ramped step,
/// a table segment): the dΔφ/dt terms must be in.
#[test]
fn derivatives_match_finite_differences() {
    let dir = std::env::temp_dir().join(format!("kinkseg-drive-fd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("t.csv");
    std::fs::write(&table, "0,0\n0.5,40\n").unwrap(); // a steep 80 rad/s slope
    for program in [
        "sine:20,3",
        "step:0.02,2.5,0.01",
        &format!("table:{}", table.display()),
    ] {
        let d = paper_drive(program);
        let h = 1e-7;
        for t in [0.0211, 0.0253, 0.1, 0.137] {
            let fd_v = (d.z(t + h) - d.z(t - h)) / (2.0 * h);
            let fd_a = (d.v(t + h) - d.v(t - h)) / (2.0 * h);
            let scale_v = d.v_max_m_s();
            let scale_a = d.a_max_m_s2();
            assert!((d.v(t) - fd_v).abs() < 1e-6 * scale_v, "{program} v at {t}");
            assert!((d.a(t) - fd_a).abs() < 1e-6 * scale_a, "{program} a at {t}");
        }
        // The subharmonic part of v depends on dΔφ/dt: dropping it would fail the check above
        // by r·A·Δφ' ≫ 1e-6 V_max for these programs.
        let t = 0.0253;
        assert!(
            d.dphi.state(t).rate.abs() * d.sub_ratio * d.amplitude_m > 1e-5 * d.v_max_m_s()
                || program.starts_with("table")
        );
    }
}

/// The sine program's subharmonic has instantaneous frequency f/2 + FMS·cos(2π·FMR·t).
#[test]
fn sine_instantaneous_frequency() {
    let d = paper_drive("sine:0.17,0.1");
    for t in [0.0, 1.0, 2.5, 4.9, 7.3] {
        let inst = d.sub_phase(t).rate / (2.0 * PI);
        let expected = 46.0 + 0.17 * (2.0 * PI * 0.1 * t).cos();
        assert_relative_eq!(inst, expected, max_relative = 1e-14);
        // and from the phase itself, by central difference
        let h = 1e-5;
        let fd = (d.sub_phase(t + h).phi - d.sub_phase(t - h).phi) / (2.0 * PI * 2.0 * h);
        assert_relative_eq!(fd, expected, max_relative = 1e-9);
    }
}

/// A jump placed by `with_continuous_step` leaves z continuous: no jump larger than the
/// sample-to-sample change of the unperturbed wave.
#[test]
fn continuous_step_keeps_z_continuous() {
    // 1 MS/s (a DAQ card): a sample's change V_max/rate is 6 % of the subharmonic's amplitude,
    // so unplaced jumps (up to 2rA) stand out.
    let rate = 1_000_000.0;
    let mut visible_unplaced = 0;
    for to in [2.0 * PI / 3.0, -1.0, 3.0, PI] {
        let raw = PlateDrive::new(
            92.0,
            Strength::AMaxG(5.0),
            0.01,
            DphiProgram::Step {
                t0_s: 0.5013,
                to_rad: to,
                ramp_s: 0.0,
                from_rad: 0.0,
            },
        )
        .unwrap();
        assert_eq!(
            raw.unplaced_jumps().len(),
            1,
            "an arbitrary instant moves z"
        );
        let (d, t_new) = raw.with_continuous_step().unwrap();
        assert!(
            (t_new - 0.5013).abs() <= 1.0 / 92.0 / 2.0 + 1e-12,
            "moved by at most T/2: {t_new}"
        );
        assert!(d.unplaced_jumps().is_empty());
        let theta = PI * 92.0 * t_new;
        let target = PI / 2.0 - to / 2.0;
        let m = (theta - target).rem_euclid(PI);
        assert!(m < 1e-9 || (PI - m) < 1e-9, "phase mod π = {m}");
        let dt = 1.0 / rate;
        let max_step = d.v_max_m_s() * dt * 1.02;
        // samples straddling the jump
        let n0 = (t_new * rate).floor() as i64;
        for n in n0 - 3..n0 + 3 {
            let (t1, t2) = (n as f64 * dt, (n + 1) as f64 * dt);
            assert!((d.z(t2) - d.z(t1)).abs() <= max_step, "jump at sample {n}");
        }
        // the unplaced step does jump by more than that
        let n = (0.5013 * rate).ceil() as i64;
        let jump = (raw.z(n as f64 * dt) - raw.z((n - 1) as f64 * dt)).abs();
        let dz = raw.unplaced_jumps()[0].1.abs();
        assert!(
            (jump - dz).abs() <= max_step,
            "unplaced jump {jump} vs predicted {dz}"
        );
        if dz > 2.0 * max_step {
            visible_unplaced += 1;
        }
    }
    assert!(
        visible_unplaced >= 2,
        "the check must see unplaced jumps larger than a sample's change"
    );
    let e = paper_drive("step:1,2,0.5")
        .with_continuous_step()
        .unwrap_err();
    assert!(matches!(e, DriveError::NoJumpToPlace(_)));
}

#[test]
fn loop_seam_is_seamless() {
    for (f, rate, program, periods) in [
        (30.0, 100_000.0, "const:0", 3u64),
        (35.0, 100_000.0, "const:0", 7),
        (40.0, 100_000.0, "const:1", 1),
        (30.0, 48_000.0, "const:0", 1),
        (92.0, 48_000.0, "sine:0.17,0.1", 460),
    ] {
        let d = PlateDrive::new(
            f,
            Strength::AMaxG(5.0),
            0.01,
            DphiProgram::parse(program, None).unwrap(),
        )
        .unwrap();
        let l = loop_length(&d, rate).unwrap();
        assert_eq!(
            l.double_periods, periods,
            "f = {f}, rate = {rate}, {program}"
        );
        let end = l.samples as f64 / rate;
        assert_relative_eq!(
            d.z(end),
            d.z(0.0),
            epsilon = 1e-12 * d.amplitude_m.max(1e-300) + 1e-15
        );
        assert_relative_eq!(d.v(end), d.v(0.0), epsilon = 1e-9 * d.v_max_m_s());
    }
    let step = paper_drive("step:1,2");
    assert!(matches!(
        loop_length(&step, 48_000.0),
        Err(DriveError::Incommensurate(_))
    ));
    // 2T = 2/92 s and a modulation period of 1/0.0917 s share no whole multiple up to the limit.
    let odd = paper_drive("sine:0.17,0.0917131");
    let e = loop_length(&odd, 48_000.0).unwrap_err();
    assert!(e.to_string().contains("modulation period"), "{e}");
}

/// A table whose rows are finite but whose slope between them is not (Δφ from −1e308 to
/// 1e308 rad in 1 s, or any step in 5e-324 s) made Δφ(t) infinite inside the segment and the
/// drive's z NaN; it is refused naming the file, the line and the two rows.
#[test]
fn table_with_an_infinite_rate_is_refused() {
    let dir = std::env::temp_dir().join(format!("kinkseg-drive-rate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, rows) in [
        ("wide.csv", "t_s,dphi_rad\n0,-1e308\n1,1e308\n"),
        ("close.csv", "0,0\n5e-324,1\n"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, rows).unwrap();
        let e = read_table(&path).unwrap_err().to_string();
        assert!(
            e.contains(name) && e.contains("line") && e.contains("not a finite number"),
            "{e}"
        );
    }
    // A steep but finite table is kept, and its phase is finite everywhere.
    let path = dir.join("steep.csv");
    std::fs::write(&path, "0,0\n1e-9,3\n1,3\n").unwrap();
    let (t, p) = read_table(&path).unwrap();
    assert_eq!((t.len(), p.len()), (3, 3));
}
