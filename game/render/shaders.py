"""GLSL for the 3D scene: the lit program (position, normal, colour; a directional light), the
skinned body's (the same lighting, its vertices skinned by bone matrices) and the blob shadows'.

Fragments are written with alpha 1, so screenshots read back opaque. Programs are built by
`lit_program()` when a renderer is created (with a GL context current), never at import.
"""

from __future__ import annotations

LIT_VERTEX = """#version 330 core
in vec3 position;
in vec3 normal;
in vec4 colour;

uniform mat4 view_proj;

out vec3 v_normal;
out vec4 v_colour;

void main() {
    gl_Position = view_proj * vec4(position, 1.0);
    v_normal = normal;
    v_colour = colour;
}
"""

LIGHTING = """
uniform vec3 light_dir;      // unit direction the light travels (from the sun toward the ground)
uniform float ambient;       // share of light that reaches every surface

vec4 lit(vec3 rgb, vec3 normal) {
    float diffuse = max(dot(normalize(normal), -light_dir), 0.0);
    return vec4(rgb * (ambient + (1.0 - ambient) * diffuse), 1.0);   // opaque: screenshots read back alpha 1
}
"""

LIT_FRAGMENT = """#version 330 core
in vec3 v_normal;
in vec4 v_colour;
out vec4 frag;
""" + LIGHTING + """
void main() {
    frag = lit(v_colour.rgb, v_normal);
}
"""


MAX_BONES = 64             # the skinned body's bone matrices (3 vec4 rows each) in one uniform array

# linear blend skinning (game.body.skinning.skin is its CPU twin and test oracle)
SKIN_FUNCTIONS = """
in vec3 position;            // the fitted rest pose (game.body.fit)
in vec3 normal;
in vec4 joints;              // up to 4 bone indices (as floats) ...
in vec4 weights;             // ... and their weights (summing to 1)
uniform vec4 bones[3 * MAX_BONES];   // row i of bone b's 3x4 matrix at bones[3 * b + i]

void skin(out vec3 p, out vec3 n) {
    // the weighted sum of the bones' matrices, applied to the rest position and normal
    vec4 r0 = vec4(0.0), r1 = vec4(0.0), r2 = vec4(0.0);
    for (int k = 0; k < 4; ++k) {
        int b = 3 * int(joints[k] + 0.5);
        r0 += weights[k] * bones[b];
        r1 += weights[k] * bones[b + 1];
        r2 += weights[k] * bones[b + 2];
    }
    vec4 h = vec4(position, 1.0);
    p = vec3(dot(r0, h), dot(r1, h), dot(r2, h));
    n = vec3(dot(r0.xyz, normal), dot(r1.xyz, normal), dot(r2.xyz, normal));
}
""".replace("MAX_BONES", str(MAX_BONES))

SKIN_VERTEX = """#version 330 core
""" + SKIN_FUNCTIONS + """
in vec4 cloth;               // the clothes' fields (game.body.fit.clothing): trousers, shoes, skin, hair
in vec2 sole;                // x: the sole's field; y: 0 the left foot, 1 the right
uniform mat4 view_proj;

out vec3 v_normal;
out vec4 v_cloth;
out vec2 v_sole;

void main() {
    vec3 p;
    skin(p, v_normal);
    gl_Position = view_proj * vec4(p, 1.0);
    v_cloth = cloth;
    v_sole = sole;
}
"""

SKIN_FRAGMENT = """#version 330 core
in vec3 v_normal;
in vec4 v_cloth;
in vec2 v_sole;
uniform vec3 cloth_colour[5];        // shirt, trousers, shoes, skin, hair (game.body.fit.CLOTHING)
uniform vec3 sole_colour[2];         // left, right: contact green or swing white
out vec4 frag;
""" + LIGHTING + """
void main() {
    // each pixel's colour from the interpolated fields: the edges run straight across triangles
    vec3 rgb = cloth_colour[0];
    if (v_cloth.x > 0.0) rgb = cloth_colour[1];
    if (v_cloth.y > 0.0) rgb = cloth_colour[2];
    if (v_cloth.z > 0.0) rgb = cloth_colour[3];
    if (v_cloth.w > 0.0) rgb = cloth_colour[4];
    if (v_sole.x > 0.0) rgb = sole_colour[v_sole.y > 0.5 ? 1 : 0];
    frag = lit(rgb, v_normal);
}
"""

SHADOW_VERTEX = """#version 330 core
in vec3 position;
in vec3 blob;                // x, y: where in the blob (-1..1 across its ellipse); z: its darkness

uniform mat4 view_proj;
out vec3 v_blob;

void main() {
    gl_Position = view_proj * vec4(position, 1.0);
    v_blob = blob;
}
"""

SHADOW_FRAGMENT = """#version 330 core
in vec3 v_blob;
out vec4 frag;

void main() {
    // a soft contact shadow: dark in the middle, fading smoothly to nothing at the rim
    float r2 = dot(v_blob.xy, v_blob.xy);
    float a = v_blob.z * pow(max(1.0 - r2, 0.0), 1.6);
    frag = vec4(0.05, 0.06, 0.08, a);
}
"""


def skin_program():
    """The skinned body's ShaderProgram: LBS in the vertex shader, the scene's lighting."""
    from pyglet.graphics.shader import Shader, ShaderProgram

    return ShaderProgram(Shader(SKIN_VERTEX, "vertex"), Shader(SKIN_FRAGMENT, "fragment"))


def shadow_program():
    """The blob shadows' ShaderProgram (alpha-blended)."""
    from pyglet.graphics.shader import Shader, ShaderProgram

    return ShaderProgram(Shader(SHADOW_VERTEX, "vertex"), Shader(SHADOW_FRAGMENT, "fragment"))


def lit_program():
    """The lit ShaderProgram (needs a current GL context)."""
    from pyglet.graphics.shader import Shader, ShaderProgram

    return ShaderProgram(Shader(LIT_VERTEX, "vertex"), Shader(LIT_FRAGMENT, "fragment"))
