// F at a list of points (scene-local), for parity with the float64 CPU path.
// Appended to field.wgsl.

@group(0) @binding(5) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> values: array<f32>;

@compute @workgroup_size(64)
fn evaluate(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&values) {
        return;
    }
    values[i] = vessel_value(points[i].xyz);
}
