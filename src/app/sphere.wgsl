// Instanced sphere impostors: each instance is a camera-facing quad; the fragment shader carves
// the sphere out of it, shades it and writes its true depth.

struct Uniforms {
    view: mat4x4<f32>,
    proj: mat4x4<f32>,
    light: vec4<f32>,
};
@group(0) @binding(0) var<uniform> u: Uniforms;

struct Out {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) center: vec3<f32>,
    @location(2) radius: f32,
    @location(3) color: vec4<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @location(0) center: vec3<f32>, @location(1) radius: f32, @location(2) color: vec4<f32>) -> Out {
    var corners = array<vec2<f32>, 4>(vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, 1.0));
    let c = corners[vi];
    let cv = (u.view * vec4<f32>(center, 1.0)).xyz;
    // Slightly larger than the sphere so that its silhouette is inside the quad in perspective.
    let pv = cv + vec3<f32>(c * radius * 1.15, 0.0);
    var o: Out;
    o.clip = u.proj * vec4<f32>(pv, 1.0);
    o.uv = c * 1.15;
    o.center = cv;
    o.radius = radius;
    o.color = color;
    return o;
}

struct FragOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
};

@fragment
fn fs_main(i: Out) -> FragOut {
    let d2 = dot(i.uv, i.uv);
    if (d2 > 1.0) {
        discard;
    }
    let n = vec3<f32>(i.uv, sqrt(1.0 - d2));
    let p = i.center + n * i.radius;
    let clip = u.proj * vec4<f32>(p, 1.0);
    let l = normalize(u.light.xyz);
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l + vec3<f32>(0.0, 0.0, 1.0));
    let spec = pow(max(dot(n, h), 0.0), 40.0);
    let rgb = i.color.rgb * (0.25 + 0.75 * diffuse) + vec3<f32>(0.35 * spec);
    var o: FragOut;
    o.color = vec4<f32>(rgb, 1.0);
    o.depth = clip.z / clip.w;
    return o;
}
