// F at a list of points (scene-local), for parity with the float64 CPU path: (F, 0, 0, 0) for
// a point whose w is 0, (F, grad F) for one whose w is 1 (evaluate.rs: FieldEvaluator).
// Appended to field.wgsl (group 0).

@group(1) @binding(0) var<storage, read> points: array<vec4<f32>>;
@group(1) @binding(1) var<storage, read_write> values: array<vec4<f32>>;

@compute @workgroup_size(64)
fn evaluate(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&values) {
        return;
    }
    let sample = vessel_sample(points[i].xyz, points[i].w != 0.0);
    values[i] = vec4<f32>(sample.value, sample.grad);
}
