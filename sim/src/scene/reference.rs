//! The scene reference: every key a DEM scene file may hold ([`crate::scene::SceneFile`] and
//! its tables), with its unit, its default, the range that is really enforced and what it means.
//!
//! This table is the single source of truth for docs/scenes.md, whose tables repeat its strings
//! cell for cell. `allowed` is read from the checks a scene goes through:
//! [`crate::scene::SceneFile::resolve`], the drive's [`crate::drive::PlateDrive::new`],
//! [`crate::drive::Strength`] and [`crate::drive::DphiProgram::parse`], and the engine's
//! [`crate::dem::World::new`]; a key that nothing checks says "not checked" (serde still
//! refuses a value of the wrong type, e.g. a negative count).
//!
//! Keys are dotted as a file spells them: top-level keys bare (`cycles`), table keys with their
//! table (`layer.sigma_m`), the fields of each `[[large]]` table as `large.FIELD`. The tables
//! `layer`, `drive` and `kink` are required, `contact` and `output` may be left out (all
//! defaults), and `[[large]]` may appear zero or more times.

/// One key of a scene file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyDoc {
    /// The dotted TOML key, as a file spells it (`layer.sigma_m`, `large.count`).
    pub key: &'static str,
    /// The unit ("—" for dimensionless values and text).
    pub unit: &'static str,
    /// The default as a user reads it ("required" when there is none).
    pub default: &'static str,
    /// The range the checks enforce, with their reason where the code gives one.
    pub allowed: &'static str,
    /// What the key means, in one sentence.
    pub meaning: &'static str,
}

/// Every key a scene file may hold, in file order.
pub const KEYS: &[KeyDoc] = &[
    // Top level.
    KeyDoc {
        key: "name",
        unit: "—",
        default: "required",
        allowed: "not checked (any string)",
        meaning: "The scene's name, kept in the resolved scene.",
    },
    KeyDoc {
        key: "description",
        unit: "—",
        default: "\"\" (empty)",
        allowed: "not checked (any string)",
        meaning: "What the scene is for, shown by kinkseg simulate --list.",
    },
    KeyDoc {
        key: "seed",
        unit: "—",
        default: "1",
        allowed: "not checked (any integer ≥ 0)",
        meaning: "Master seed of the random packing (the lattice jitter) the preparation starts from.",
    },
    KeyDoc {
        key: "cycles",
        unit: "periods T",
        default: "required",
        allowed: "a finite number ≥ 0 (kinkseg simulate --cycles, which overrides it, must be > 0)",
        meaning: "Driven periods T of the production run, after the preparation.",
    },
    // [layer]
    KeyDoc {
        key: "layer.sigma_m",
        unit: "m",
        default: "required",
        allowed: "a finite number > 0",
        meaning: "Small-grain diameter σ, the length unit of the engine.",
    },
    KeyDoc {
        key: "layer.density_kg_m3",
        unit: "kg/m³",
        default: "required",
        allowed: "a finite number > 0",
        meaning: "Small-grain density, which with σ sets the mass unit.",
    },
    KeyDoc {
        key: "layer.lx_m",
        unit: "m",
        default: "required",
        allowed: "a finite number > 0",
        meaning: "Box length along x, with sidewalls at 0 and Lx.",
    },
    KeyDoc {
        key: "layer.ly_m",
        unit: "m",
        default: "required",
        allowed: "a finite number > 0, and ≥ 3 · (largest diameter + contact.neighbor_skin · σ), the small grains' σ included (the periodic cell list needs 3 cells across y)",
        meaning: "Box width along y, which is periodic.",
    },
    KeyDoc {
        key: "layer.depth",
        unit: "small-grain layers",
        default: "required",
        allowed: "a finite number from 0 to 200; the scene must hold some grain (N = round(depth · Lx · Ly / σ²) ≥ 1, or a large grain); with kink.seed = true at most the distance in σ from the kink to the nearer sidewall (a kink needs the flat f/2 state on both sides)",
        meaning: "Layer depth N σ² / (Lx Ly), which sets the number N of small grains.",
    },
    // [[large]]
    KeyDoc {
        key: "large.name",
        unit: "—",
        default: "required",
        allowed: "not checked (any string)",
        meaning: "Name of the large species, kept in the resolved scene.",
    },
    KeyDoc {
        key: "large.diameter_m",
        unit: "m",
        default: "required",
        allowed: "a finite number > 0 (it also enters the layer.ly_m rule and the band rule of large.x_min_m)",
        meaning: "Diameter of the species' grains.",
    },
    KeyDoc {
        key: "large.density_kg_m3",
        unit: "kg/m³",
        default: "required",
        allowed: "a finite number > 0",
        meaning: "Density of the species' grains.",
    },
    KeyDoc {
        key: "large.count",
        unit: "—",
        default: "required",
        allowed: "not checked (any integer ≥ 0)",
        meaning: "How many grains of the species the layer holds.",
    },
    KeyDoc {
        key: "large.start",
        unit: "—",
        default: "\"surface\"",
        allowed: "`surface` or `bottom`",
        meaning: "Where the species starts, on top of the small grains (`surface`) or on the plate under them (`bottom`); the preparation puts every large species at the bottom as soon as one says `bottom`.",
    },
    KeyDoc {
        key: "large.x_min_m",
        unit: "m",
        default: "the left wall (0)",
        allowed: "x_min_m ≥ 0, x_max_m ≤ layer.lx_m and x_max_m − x_min_m ≥ diameter_m (a band inside the box at least one diameter wide)",
        meaning: "Left end of the band along x that the species starts in.",
    },
    KeyDoc {
        key: "large.x_max_m",
        unit: "m",
        default: "the right wall (layer.lx_m)",
        allowed: "checked with large.x_min_m (and reported under that name): x_min_m ≥ 0, x_max_m ≤ layer.lx_m and x_max_m − x_min_m ≥ diameter_m",
        meaning: "Right end of the band along x that the species starts in.",
    },
    KeyDoc {
        key: "large.bands_m",
        unit: "m",
        default: "none (one band, x_min_m to x_max_m)",
        allowed: "a non-empty list of [x_min, x_max] pairs, each inside [0, layer.lx_m] and at least one diameter wide, no two overlapping; not with x_min_m or x_max_m",
        meaning: "Several bands along x that the species starts in, all on the species' own floor; grain n starts in band n mod (number of bands), so the count is dealt out in turn.",
    },
    // [drive]
    KeyDoc {
        key: "drive.frequency_hz",
        unit: "Hz",
        default: "required",
        allowed: "a finite number > 0",
        meaning: "Frequency f of the fundamental; the period is T = 1/f.",
    },
    KeyDoc {
        key: "drive.amplitude_m",
        unit: "m",
        default: "none (give exactly one of amplitude_m, a_max_g, v_max_m_s)",
        allowed: "a finite number > 0; exactly one of amplitude_m, a_max_g and v_max_m_s; the plate's peak speed A(2πf + rπf) times contact.contact_time_s / π (the least a landing compresses a contact) at most contact.overlap_limit · σ; over 20 g or A over 1 cm is unusual and needs kinkseg simulate --allow-unusual",
        meaning: "Displacement amplitude A of the fundamental.",
    },
    KeyDoc {
        key: "drive.a_max_g",
        unit: "g (9.80665 m/s²)",
        default: "none (give exactly one of amplitude_m, a_max_g, v_max_m_s)",
        allowed: "a finite number > 0; exactly one of amplitude_m, a_max_g and v_max_m_s; the plate's peak speed A(2πf + rπf) times contact.contact_time_s / π (the least a landing compresses a contact) at most contact.overlap_limit · σ; over 20 g or A over 1 cm is unusual and needs kinkseg simulate --allow-unusual",
        meaning: "Peak acceleration of the fundamental, a_max = A (2πf)², in units of standard gravity.",
    },
    KeyDoc {
        key: "drive.v_max_m_s",
        unit: "m/s",
        default: "none (give exactly one of amplitude_m, a_max_g, v_max_m_s)",
        allowed: "a finite number > 0; exactly one of amplitude_m, a_max_g and v_max_m_s; the plate's peak speed A(2πf + rπf) times contact.contact_time_s / π (the least a landing compresses a contact) at most contact.overlap_limit · σ; over 20 g or A over 1 cm is unusual and needs kinkseg simulate --allow-unusual",
        meaning: "Peak velocity of the fundamental, V_max = 2πf A.",
    },
    KeyDoc {
        key: "drive.sub_ratio",
        unit: "—",
        default: "0 (no subharmonic; kinkseg drive's own default is 0.01)",
        allowed: "a finite number ≥ 0, inside the peak-speed rule of the strength; over 0.5 is unusual (the subharmonic is a perturbation) and needs kinkseg simulate --allow-unusual",
        meaning: "Ratio r of the subharmonic's amplitude to A, in z = A sin(2πft) + r A sin(πft + Δφ(t)).",
    },
    KeyDoc {
        key: "drive.dphi",
        unit: "rad (in a program string)",
        default: "\"const:0\"",
        allowed: "a program const:PHI, step:T0,TO[,RAMP[,FROM]], sine:FMS,FMR[,PHI0] or table:FILE.csv (docs/drive.md) with finite numbers, RAMP ≥ 0, FMR > 0 and table times strictly increasing (a table path is read relative to the current directory); a jump (a step with RAMP = 0) must sit where z stays continuous (kinkseg drive --continuous-step prints the instant) or be given a ramp",
        meaning: "Program of the subharmonic's phase Δφ(t), in the grammar of kinkseg drive --dphi (phases in rad, or with a deg suffix).",
    },
    // [contact]
    KeyDoc {
        key: "contact.contact_time_s",
        unit: "s",
        default: "0.005 τ, with τ = √(σ/g) and g = 9.80665 m/s²",
        allowed: "a finite number > 0",
        meaning: "Contact time t_c of every grain-grain and grain-wall contact; the resolved scene always holds its value.",
    },
    KeyDoc {
        key: "contact.steps_per_contact",
        unit: "—",
        default: "50",
        allowed: "a finite number ≥ 10 (dt above t_c/10 resolves a contact in under 10 steps, which the engine refuses); ≥ 1 with contact.force_dt = true (a contact shorter than one step is not resolved at all)",
        meaning: "Time steps per contact t_c/dt, which sets the time step dt = t_c / steps_per_contact.",
    },
    KeyDoc {
        key: "contact.restitution_model",
        unit: "—",
        default: "\"paper\"",
        allowed: "`paper` or `constant`",
        meaning: "The restitution rule: `paper` gives e(v) = 1 − (1 − ε)(v/√(gσ))^(3/4) below √(gσ) and ε above, capped at 0.95, `constant` gives e at every impact speed.",
    },
    KeyDoc {
        key: "contact.restitution",
        unit: "—",
        default: "0.7",
        allowed: "0 < e ≤ 1; ε < 1 with restitution_model = `paper` (use `constant` for e = 1)",
        meaning: "The coefficient of restitution e of the constant rule, or ε, that of fast impacts, of the paper's rule.",
    },
    KeyDoc {
        key: "contact.friction",
        unit: "—",
        default: "0.5",
        allowed: "a finite μ ≥ 0",
        meaning: "Coulomb friction coefficient μ; 0 means no tangential force, so the grains never rotate.",
    },
    KeyDoc {
        key: "contact.tangential_damping_ratio",
        unit: "—",
        default: "1",
        allowed: "a finite number ≥ 0",
        meaning: "Ratio γ_t/γ_n of tangential to normal damping: about 1 matches Walton's β = 0.35 (the paper's scenes), 0.5 is LAMMPS's choice.",
    },
    KeyDoc {
        key: "contact.overlap_limit",
        unit: "σ",
        default: "0.05",
        allowed: "0 < limit < 0.5 σ",
        meaning: "Largest overlap, as a fraction of σ, before the run stops with an error (the starting positions are held to it too).",
    },
    KeyDoc {
        key: "contact.neighbor_skin",
        unit: "σ",
        default: "0.1",
        allowed: "0 < skin ≤ 1 σ (it also enters the layer.ly_m rule)",
        meaning: "Neighbour-list skin as a fraction of σ, a speed knob only: results stay exact (see kinkseg bench dem).",
    },
    KeyDoc {
        key: "contact.force_dt",
        unit: "—",
        default: "false",
        allowed: "not checked (true or false)",
        meaning: "Run with dt above t_c/10 (steps_per_contact < 10), otherwise refused, letting e, t_c and the overlap drift; written to the resolved scene only when true.",
    },
    // [kink]
    KeyDoc {
        key: "kink.seed",
        unit: "—",
        default: "required",
        allowed: "not checked (true or false)",
        meaning: "Whether to seed one kink (false: the layer is left as the drive makes it).",
    },
    KeyDoc {
        key: "kink.x_m",
        unit: "m",
        default: "the centre (layer.lx_m / 2)",
        allowed: "inside the middle 80 % of the box, 0.1 · Lx < x_m < 0.9 · Lx; checked only when kink.seed = true",
        meaning: "Where the kink is seeded, measured from the left wall.",
    },
    KeyDoc {
        key: "kink.f2_cycles",
        unit: "periods T",
        default: "16",
        allowed: "0 … 10000, finite (driven before the kink is formed, during preparation; the f/2 state forms within tens); rounded up to a whole number of 2T, at least one",
        meaning: "Periods T driven to reach the f/2 state before the kink is formed (driven with kink.seed = false too).",
    },
    // [output]
    KeyDoc {
        key: "output.strobe_phase_rad",
        unit: "rad",
        default: "0",
        allowed: "any finite phase (it sets every strobe's time; taken modulo 2π)",
        meaning: "Drive phase of the fundamental at each strobe.",
    },
    KeyDoc {
        key: "output.strobe_every_periods",
        unit: "periods T",
        default: "1",
        allowed: "an integer ≥ 1",
        meaning: "Strobe once per this many periods T (1: every T, 2: once per f/2 cycle).",
    },
    KeyDoc {
        key: "output.series_per_period",
        unit: "rows per T",
        default: "20",
        allowed: "an integer ≥ 20 rows per period T",
        meaning: "Rows of series.csv per period T.",
    },
    KeyDoc {
        key: "output.checkpoint_every_cycles",
        unit: "periods T",
        default: "10",
        allowed: "a finite number ≥ 0.01 (each checkpoint writes the whole state, about 780 B a grain; a value ≥ cycles leaves only the last one)",
        meaning: "A checkpoint is written every this many periods T.",
    },
];
