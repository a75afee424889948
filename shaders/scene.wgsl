// The scene shader: lab-frame triangles with per-vertex colour, lit by a hemisphere ambient
// (sky above, ground bounce below), one key light (Lambert plus a little Blinn-Phong) and a
// dim fill from the other side. Colours arrive linear; the sRGB target encodes them.

struct Globals {
    view_proj: mat4x4<f32>,
    // Camera position (w unused).
    eye: vec4<f32>,
    // Unit vector towards the key light (w unused).
    key_dir: vec4<f32>,
    // Unit vector towards the fill light (w unused).
    fill_dir: vec4<f32>,
    // Hemisphere ambient: light from above (+z) and from below.
    sky: vec4<f32>,
    ground: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    // x: how much the lights shade it (1: fully; 0: shows its colour as is, for colour-mapped
    // taxels); y: 1 draws a floor checker that fades where it would alias; z: metres the vertex
    // is pulled toward the camera (taxels, so that a pad pressed into an object still shows).
    @location(3) material: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) material: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let pulled = v.position + normalize(g.eye.xyz - v.position) * v.material.z;
    out.clip = g.view_proj * vec4<f32>(pulled, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.color = v.color;
    out.material = v.material;
    return out;
}

// A 5 cm checker on the xy plane, box-filtered so that it fades to its mean where its squares
// get smaller than a pixel (otherwise it would shimmer and make the golden images fragile).
fn checker(p: vec2<f32>) -> f32 {
    let s = p / 0.05;
    let w = max(fwidth(s), vec2<f32>(1e-4)) * 1.5;
    // Integral of a square wave, differenced over the filter width.
    let i = (abs(fract((s - 0.5 * w) * 0.5) - 0.5) - abs(fract((s + 0.5 * w) * 0.5) - 0.5)) / w;
    return 0.5 - 0.5 * i.x * i.y;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    // Back faces are culled: every mesh is closed and wound counter-clockwise from outside.
    let n = normalize(in.normal);
    var base = in.color.rgb;
    if (in.material.y > 0.5) {
        base = base * (0.9 + 0.1 * checker(in.world.xy));
    }
    let ambient = mix(g.ground.rgb, g.sky.rgb, 0.5 + 0.5 * n.z);
    let key = max(dot(n, g.key_dir.xyz), 0.0);
    let fill = max(dot(n, g.fill_dir.xyz), 0.0);
    let view = normalize(g.eye.xyz - in.world);
    let half_vec = normalize(view + g.key_dir.xyz);
    let spec = pow(max(dot(n, half_vec), 0.0), 40.0) * 0.12 * step(0.0, key);
    let lit = base * (ambient + vec3<f32>(0.75 * key + 0.2 * fill)) + vec3<f32>(spec);
    let shaded = mix(base, lit, in.material.x);
    // Alpha matters only to the translucent pass (blended); the opaque pass does not blend.
    return vec4<f32>(shaded, in.color.a);
}
