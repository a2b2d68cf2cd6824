// The raymarched views: a fragment shader marches every pixel's ray from the camera to the
// first point where F changes sign (the wall, from inside the lumen or from outside the
// vessels) and shades the wall there, starting from the pixel's hint (hint.wgsl) where the
// view is hinted. After field.wgsl, screen.wgsl and camera.wgsl (the ray of a pixel) and the
// generated outcomes; the Rust side is src/render/view.rs (View, Marching, Outcome) and
// src/render/accel.rs (the grid).

// accel.rs: CellBound, one per cell of the grid in field.grid_* (the renderer's index).
struct CellBound {
    lipschitz: f32,
    side: i32,
}

// view.rs: GpuView. The camera (camera.wgsl) and how its rays are marched and shaded.
struct View {
    camera: Camera,
    far: f32,
    resolution: f32,
    accelerated: u32,
    max_steps: u32,
    global_lipschitz: f32,
    light_falloff: f32,
    fog_distance: f32,
    overview: u32,
    bracket: f32,
    wall_colour: u32,
    hinted: u32,
    hint_distance: f32,
}

// tint.rs: TintSection, one per section.
struct TintSection {
    arc: f32,
    first: u32,
    count: u32,
    step: f32,
}

// Group 1, after the field's group 0: the view (one per view kind) and the scene's tables.
@group(1) @binding(0) var<uniform> view: View;
@group(1) @binding(1) var<storage, read> cell_bounds: array<CellBound>;
@group(1) @binding(2) var<storage, read> tint_sections: array<TintSection>;
@group(1) @binding(3) var<storage, read> tint_values: array<f32>;
// Group 2: the hint pass's output (hint.wgsl) for this frame's targets, read where
// view.hinted is 1.
@group(2) @binding(0) var hints: texture_2d<f32>;

// accel.rs: INSIDE, OUTSIDE.
const INSIDE: i32 = 1;
const OUTSIDE: i32 = -1;

// Past a cell's face by this much, mm, so that the next sample lies in the next cell.
const STEP_PAST: f32 = 1e-4;

// Distance along d from p to the far face of the cell holding p.
fn cell_exit(p: vec3<f32>, d: vec3<f32>) -> f32 {
    let lo = field.grid_origin + floor((p - field.grid_origin) / field.grid_cell) * field.grid_cell;
    let face = select(lo, lo + vec3<f32>(field.grid_cell), d > vec3<f32>(0.0));
    let t = select(vec3<f32>(1e30), (face - p) / d, d != vec3<f32>(0.0));
    return max(min(t.x, min(t.y, t.z)), 0.0);
}

// The ray parameters [near, far] inside the grid's box (near > far: it misses the box).
fn grid_span(o: vec3<f32>, d: vec3<f32>) -> vec2<f32> {
    let lo = field.grid_origin;
    let hi = lo + vec3<f32>(field.grid_dims) * field.grid_cell;
    let inv = 1.0 / d;
    let a = (lo - o) * inv;
    let b = (hi - o) * inv;
    let near = max(max(min(a.x, b.x), min(a.y, b.y)), max(min(a.z, b.z), 0.0));
    let far = min(min(max(a.x, b.x), max(a.y, b.y)), max(a.z, b.z));
    return vec2<f32>(near, far);
}

// F (and grad F with `grad`) and the dominant section at p: over the candidates of p's
// acceleration cell (VesselField::value, with the grid of accel.rs as the index: the renderer
// packs it in place of the support-box index), or over every section
// (VesselField::value_brute_force) when unaccelerated. march calls it from one place only, so
// that the shader holds one copy of the field: compile time grows with every copy.
fn field_at(p: vec3<f32>, grad: bool) -> Sample {
    if view.accelerated == 1u {
        return vessel_sample(p, grad);
    }
    return fold_range(p, 0u, field.section_count, false, grad);
}

struct Hit {
    t: f32,
    hit: bool,
    finished: bool,
    evaluations: u32,
    // Acceleration cells looked up (every step's, crossed or marched).
    cells: u32,
    normal: vec3<f32>,
    // The dominant section at the wall.
    section: u32,
    // view.rs: Outcome, how the ray was marched (OUTCOME_*).
    outcome: u32,
    // Evaluations of F with its gradient (of `evaluations`).
    gradients: u32,
}

// The bracket (t_a, g_a > 0) .. (t_b, g_b <= 0) of the wall; `kept` is 1 when t_a moved last,
// -1 when t_b did (the Illinois variant of regula falsi halves the value of an end kept twice).
struct Bracket {
    ta: f32,
    ga: f32,
    tb: f32,
    gb: f32,
    kept: i32,
}

// Where the secant through the bracket's ends meets g = 0.
fn bracket_root(b: Bracket) -> f32 {
    return b.ta + (b.tb - b.ta) * b.ga / (b.ga - b.gb);
}

// The Illinois step with g = gc at tc = bracket_root(b).
fn illinois(b: Bracket, tc: f32, gc: f32) -> Bracket {
    var n = b;
    if gc > 0.0 {
        n.ta = tc;
        n.ga = gc;
        n.gb = select(b.gb, 0.5 * b.gb, b.kept == 1);
        n.kept = 1;
    } else {
        n.tb = tc;
        n.gb = gc;
        n.ga = select(b.ga, 0.5 * b.ga, b.kept == -1);
        n.kept = -1;
    }
    return n;
}

// The fraction of the tent's longest step under a linear g that march tries.
const OVER_RELAX: f32 = 0.95;
// Most regula falsi steps in a bracket.
const REFINE_STEPS: u32 = 6u;
// A hinted ray's Newton step no longer than this, mm, places the wall: the step's own error
// is about (g'' / 2 g') s^2 along the ray, under 1e-4 mm for curvatures up to 1/mm.
const HINT_CONVERGED: f32 = 0.01;
// Most Newton evaluations from a hint before the ray is marched exactly instead.
const HINT_STEPS: u32 = 4u;
// The cosine below which a hint's reach (the mesh's distance over the cosine) stops growing:
// at grazing incidence the bracket is view.bracket.
const HINT_COSINE_FLOOR: f32 = 0.05;

// The phases of march.
const START: u32 = 0u;
const STEP: u32 = 1u;
const PROBE: u32 = 2u;
const REFINE: u32 = 3u;
const NORMAL: u32 = 4u;
const DONE: u32 = 5u;
const NEWTON: u32 = 6u;

// view.rs: the marching contract. Let g = side F, side the sign of F at the camera, so that
// g > 0 up to the wall. A step s from t (g = g0 > 0) to t + s (g = g1) is accepted only when
// g0 + g1 > L s: then g > 0 on the whole step, as the two cones of slope L from its ends
// cannot reach 0. The step tried is over-relaxed (Keinert et al. 2014): with m the slope of
// g over the last accepted step, the longest step the tent would accept were g linear,
// 2 g0 / (L - m), times OVER_RELAX, and never less than the sphere step g0 / L; where the
// secant predicts the wall within view.bracket, the step tries just past it instead, to
// bracket the wall (no step within the tent ever reaches it). A rejected step falls back to
// the sphere step, which the tent always accepts (g1 >= g0 - L s = 0), so a rejection costs
// one evaluation and no more. A step that ends at g <= 0 and
// is no longer than view.bracket holds the first wall (up to a lumen thinner than the
// bracket behind a wall thinner than it) and is refined by regula falsi. Where the tent keeps
// rejecting because L far exceeds the slope along the ray (grazing rays), the secant through
// the step's ends predicts the wall and one probe just past it tries to bracket it there, or,
// failing that, to pass the tent test with the longer step. F's jumps (field-math.md section 6)
// happen only where F < -h + delta_b, never between a wall and the camera's side.
//
// Accelerated, L is the bound of the ray's current cell, steps end just past the cell's far
// face, and cells proven to be on the camera's side are crossed without evaluating F. Off,
// every evaluation visits every section and L is one global bound.
//
// The march is a loop of phases with one evaluation of F per iteration (START at the camera,
// STEP and PROBE along the ray, REFINE in the bracket, NORMAL at the wall, the one with grad
// F): one call site of F in the whole shader. A ray whose loop ends before it met a wall or
// left the model (view.max_steps, or lavapipe's limit of about 65,535 loop iterations in all)
// returns finished = false.
//
// Hinted (view.hinted), the ray starts at its hint (hint.wgsl: x the distance to the hint
// mesh, y the signed cosine, whose sign gives the camera's side): the wall is taken to lie in
// the window [t_h - r, t_h + r], r the mesh's measured distance over the cosine (at most
// view.bracket), and NEWTON places it from F and grad F at t_h: a Newton step of at most
// HINT_CONVERGED ends the ray one step past the last evaluation, with the normal of that
// evaluation; a point with g > 0 moves the window's near end to it and one with g <= 0 its
// far end, and once both ends are known a Newton step that leaves them is replaced by regula
// falsi between them. A step past the far end from g > 0 (the lumen goes on past the window)
// continues with the exact march from that point (OUTCOME_BEYOND); one before the near end
// from g <= 0 (the wall came before the window: OUTCOME_BEFORE), a step that does not descend,
// or HINT_STEPS evaluations without convergence (OUTCOME_REJECTED) start the exact march
// from the camera, as does a pixel the mesh does not cover (OUTCOME_NO_HINT). Every pixel is
// thus a wall placed on F = 0, a miss or an unfinished ray of the exact march, never the
// mesh's own point.
fn march(o: vec3<f32>, d: vec3<f32>, hint: vec2<f32>) -> Hit {
    var result = Hit(0.0, false, false, 0u, 0u, vec3<f32>(0.0), NO_SECTION, OUTCOME_EXACT, 0u);
    var phase = START;
    var side = 1.0;
    var far = view.far;
    var t = 0.0;
    var g = 0.0;
    var known = false;
    var relax = false;
    var slope = 0.0;
    var lipschitz = view.global_lipschitz;
    var step = 0.0;
    var b = Bracket(0.0, 0.0, 0.0, 0.0, 0);
    var refined = 0u;
    // The hinted window [lo, hi], and g at its ends once evaluated there.
    var lo = 0.0;
    var hi = 0.0;
    var g_lo = 0.0;
    var g_hi = 0.0;
    var lo_known = false;
    var hi_known = false;
    var newton = 0u;
    if view.hinted == 1u {
        result.outcome = OUTCOME_NO_HINT;
        if hint.x >= 0.0 {
            result.outcome = OUTCOME_HINTED;
            side = select(-1.0, 1.0, hint.y > 0.0);
            let cosine = max(abs(hint.y), HINT_COSINE_FLOOR);
            let reach = min(view.hint_distance / cosine + view.resolution, view.bracket);
            lo = max(hint.x - reach, 0.0);
            hi = hint.x + reach;
            t = hint.x;
            if view.accelerated == 1u {
                far = min(far, grid_span(o, d).y);
            }
            phase = NEWTON;
        }
    }
    for (var i = 0u; i < view.max_steps && phase != DONE; i++) {
        // The sample: p, at ray parameter `at` (STEP, PROBE, REFINE).
        var p = o;
        var at = 0.0;
        var evaluate = true;
        if phase == STEP {
            let here = o + d * t;
            var limit = far - t;
            if t >= far {
                phase = DONE;
                result.finished = true;
                evaluate = false;
            } else if view.accelerated == 1u {
                let c = grid_cell(here);
                result.cells += 1u;
                if c < 0 {
                    phase = DONE;
                    result.finished = true;
                    evaluate = false;
                } else {
                    let bound = cell_bounds[c];
                    limit = min(limit, cell_exit(here, d) + STEP_PAST);
                    lipschitz = bound.lipschitz;
                    if f32(bound.side) == side {
                        t += limit;
                        known = false;
                        evaluate = false;
                    }
                }
            }
            if evaluate {
                step = 0.0;
                if known {
                    var s = g / lipschitz;
                    if relax {
                        let m = min(slope, 0.5 * lipschitz);
                        s = max(s, OVER_RELAX * 2.0 * g / (lipschitz - m));
                        let past = g / max(-slope, 1e-30) * 1.02 + view.resolution;
                        if slope < 0.0 && past <= view.bracket {
                            s = max(s, past);
                        }
                    }
                    step = min(s, limit);
                }
                at = t + step;
                p = o + d * at;
            }
        } else if phase == PROBE {
            at = t + step;
            p = o + d * at;
        } else if phase == NEWTON {
            at = t;
            p = o + d * t;
        } else if phase == REFINE {
            if b.tb - b.ta <= view.resolution || refined == REFINE_STEPS {
                result.t = bracket_root(b);
                phase = NORMAL;
            } else {
                at = bracket_root(b);
                p = o + d * at;
            }
        }
        if phase == NORMAL {
            p = o + d * result.t;
        }
        if !evaluate {
            continue;
        }

        let with_grad = phase == NORMAL || phase == NEWTON;
        let sample = field_at(p, with_grad);
        let value = sample.value;
        result.evaluations += 1u;
        result.gradients += u32(with_grad);

        let gv = side * value;
        if phase == START {
            side = select(-1.0, 1.0, value > 0.0);
            g = abs(value);
            known = true;
            phase = STEP;
            if value == 0.0 {
                phase = NORMAL;
            } else if view.accelerated == 1u {
                let span = grid_span(o, d);
                far = min(far, span.y);
                if span.x > 0.0 {
                    // Into the grid by more than float32's error in o + d t, which puts a
                    // point on the face on either side of it: outside, the ray would end
                    // there. No wall is that close to the grid's faces (F = -h on them).
                    t = span.x + STEP_PAST + 1e-6 * (length(o) + span.x);
                    known = false;
                }
            }
        } else if phase == STEP {
            if step == 0.0 {
                g = gv;
                known = true;
                relax = false;
                if g <= 0.0 {
                    result.t = t;
                    phase = NORMAL;
                }
            } else if g + gv > lipschitz * step {
                slope = (gv - g) / step;
                relax = true;
                t += step;
                g = gv;
                if g <= 0.0 {
                    result.t = t;
                    phase = NORMAL;
                }
            } else if gv <= 0.0 && step <= view.bracket {
                b = Bracket(t, g, at, gv, 0);
                refined = 0u;
                phase = REFINE;
            } else {
                relax = false;
                if gv > 0.0 && gv < g {
                    let sx = step * g / (g - gv) * 1.02 + view.resolution;
                    if sx <= view.bracket {
                        step = sx;
                        phase = PROBE;
                    }
                }
            }
        } else if phase == PROBE {
            phase = STEP;
            if gv <= 0.0 {
                b = Bracket(t, g, at, gv, 0);
                refined = 0u;
                phase = REFINE;
            } else if g + gv > lipschitz * step {
                slope = (gv - g) / step;
                relax = true;
                t += step;
                g = gv;
            }
        } else if phase == NEWTON {
            newton += 1u;
            if gv > 0.0 {
                lo = t;
                g_lo = gv;
                lo_known = true;
            } else {
                hi = t;
                g_hi = gv;
                hi_known = true;
            }
            let along = side * dot(sample.grad, d);
            let descends = along < 0.0;
            let s = -gv / along;
            var next = t + s;
            var placed = descends && abs(s) <= HINT_CONVERGED && next >= 0.0;
            var restart = false;
            if !placed && lo_known && hi_known {
                if !(descends && next > lo && next < hi) {
                    next = lo + (hi - lo) * g_lo / (g_lo - g_hi);
                }
                placed = hi - lo <= view.resolution;
            } else if !placed && descends && next > hi {
                result.outcome = OUTCOME_BEYOND;
                phase = STEP;
                g = gv;
                known = true;
                relax = false;
            } else if !placed {
                if descends && next < lo {
                    result.outcome = OUTCOME_BEFORE;
                    restart = true;
                } else if !descends {
                    result.outcome = OUTCOME_REJECTED;
                    restart = true;
                }
            }
            if placed {
                phase = DONE;
                result.finished = true;
                if next <= far {
                    result.t = next;
                    result.hit = true;
                    let n = sample.grad;
                    result.normal = select(vec3<f32>(0.0), normalize(n), length(n) > 0.0);
                    result.section = sample.section;
                }
            } else if phase == NEWTON && newton == HINT_STEPS {
                result.outcome = OUTCOME_REJECTED;
                restart = true;
            } else if phase == NEWTON && !restart {
                t = next;
            }
            if restart {
                phase = START;
                t = 0.0;
                far = view.far;
                known = false;
                relax = false;
                lipschitz = view.global_lipschitz;
            }
        } else if phase == REFINE {
            b = illinois(b, at, gv);
            refined += 1u;
        } else if phase == NORMAL {
            let n = sample.grad;
            result.section = sample.section;
            result.hit = true;
            result.finished = true;
            result.normal = select(vec3<f32>(0.0), normalize(n), length(n) > 0.0);
            phase = DONE;
        }
    }
    return result;
}

const WALL: vec3<f32> = vec3<f32>(0.80, 0.36, 0.32);
const OUTER_WALL: vec3<f32> = vec3<f32>(0.85, 0.30, 0.28);
const INSIDE_BACKGROUND: vec3<f32> = vec3<f32>(0.02, 0.05, 0.12);
const OVERVIEW_BACKGROUND: vec3<f32> = vec3<f32>(0.93, 0.94, 0.96);
const FOG: vec3<f32> = vec3<f32>(0.03, 0.01, 0.01);
// A ray that ran out of steps before it found a wall or left the model.
const UNFINISHED: vec3<f32> = vec3<f32>(0.25, 0.0, 0.3);

// tint.rs: WallColour::Area, and NO_STENOSIS.
const AREA: u32 = 1u;
const NO_STENOSIS: f32 = 3.4028235e38;

// tint.rs: tint_colour, the ramp of TINT_STOPS and TINT_COUNT (prepended) at a local area stenosis.
fn tint_colour(stenosis: f32) -> vec3<f32> {
    let count = i32(TINT_COUNT);
    if stenosis <= TINT_STOPS[0].w {
        return TINT_STOPS[0].xyz;
    }
    for (var k = 1; k < count; k++) {
        let a = TINT_STOPS[k - 1];
        let b = TINT_STOPS[k];
        if stenosis <= b.w {
            return a.xyz + (b.xyz - a.xyz) * ((stenosis - a.w) / (b.w - a.w));
        }
    }
    return TINT_STOPS[count - 1].xyz;
}

// tint.rs: the wall's colour at p, a point of the wall whose dominant section is `id`:
// `plain` where the stenosis there is not known.
fn wall_tint(p: vec3<f32>, id: u32, plain: vec3<f32>) -> vec3<f32> {
    if view.wall_colour != AREA || id == NO_SECTION {
        return plain;
    }
    let table = tint_sections[id];
    if table.count == 0u {
        return plain;
    }
    let stenosis = table_stenosis(table, table.arc + placement_local(sections[id], p).z);
    if stenosis == NO_STENOSIS {
        return plain;
    }
    return tint_colour(stenosis);
}

// tint.rs: table_stenosis, a branch's stenosis table (count > 0) at arc length s.
fn table_stenosis(table: TintSection, s: f32) -> f32 {
    let last = table.count - 1u;
    let x = clamp(s / table.step, 0.0, f32(last));
    let k = min(u32(x), last);
    let u = x - f32(k);
    let v0 = tint_values[table.first + select(k - 1u, 0u, k == 0u)];
    let v1 = tint_values[table.first + k];
    let v2 = tint_values[table.first + min(k + 1u, last)];
    let v3 = tint_values[table.first + min(k + 2u, last)];
    if v1 == NO_STENOSIS || v2 == NO_STENOSIS {
        return NO_STENOSIS;
    }
    if v0 == NO_STENOSIS || v3 == NO_STENOSIS {
        return v1 + (v2 - v1) * u;
    }
    let a = 2.0 * v0 - 5.0 * v1 + 4.0 * v2 - v3;
    let b = -v0 + 3.0 * v1 - 3.0 * v2 + v3;
    return v1 + 0.5 * u * ((v2 - v0) + u * (a + u * b));
}

// An endoscope's look, with n the wall's normal (grad F at the hit, from march) and `base`
// its colour: a headlight at the camera with distance
// falloff, diffuse plus a wet specular highlight (light and eye coincide, so the half vector
// is -d), fog with depth. The overview lights the outer wall the same way, without falloff
// or fog.
fn shade(n: vec3<f32>, d: vec3<f32>, t: f32, base: vec3<f32>) -> vec3<f32> {
    let facing = abs(dot(n, d));
    if view.overview == 1u {
        let specular = 0.25 * pow(facing, 24.0);
        return base * (0.18 + 0.82 * facing) + vec3<f32>(specular);
    }
    let light = 1.0 / (1.0 + (t / view.light_falloff) * (t / view.light_falloff));
    let specular = 0.55 * pow(facing, 40.0);
    let lit = base * (0.05 + 0.95 * facing * light) + vec3<f32>(specular * light);
    return mix(FOG, lit, exp(-t / view.fog_distance));
}

struct Pixel {
    @location(0) colour: vec4<f32>,
    @location(1) depth: f32,
    @location(2) evaluations: u32,
    @location(3) cells: u32,
    @location(4) outcome: u32,
    @location(5) gradients: u32,
}

@fragment
fn march_pixel(@builtin(position) at: vec4<f32>) -> Pixel {
    let d = ray_direction(view.camera, at.x, at.y);
    var hint = vec2<f32>(-1.0, 0.0);
    if view.hinted == 1u {
        hint = textureLoad(hints, vec2<i32>(at.xy), 0).xy;
    }
    let hit = march(view.camera.position, d, hint);
    var colour = select(INSIDE_BACKGROUND, OVERVIEW_BACKGROUND, view.overview == 1u);
    var depth = -1.0;
    if hit.hit {
        let plain = select(WALL, OUTER_WALL, view.overview == 1u);
        let base = wall_tint(view.camera.position + d * hit.t, hit.section, plain);
        colour = shade(hit.normal, d, hit.t, base);
        depth = hit.t;
    } else if !hit.finished {
        colour = UNFINISHED;
        depth = -2.0;
    }
    return Pixel(
        vec4<f32>(encode_srgb(colour), 1.0),
        depth,
        hit.evaluations,
        hit.cells,
        hit.outcome,
        hit.gradients,
    );
}
