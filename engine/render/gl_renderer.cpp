// The 3D view (render.hpp): an off-screen OpenGL ES 3 context through EGL (the surfaceless
// platform of Mesa, else the device platform), the scene drawn into a multisampled
// framebuffer, resolved, read back and turned into a BGR image.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <sstream>

#include "render/gl_scene.hpp"
#include "render/render.hpp"

namespace shufa::render {

cv::Point2d projectToImage(const Camera& camera, const cv::Size& frame,
                           const Eigen::Vector3d& point_mm) {
  const Eigen::Vector4d clip = gl::viewProjection(camera, frame) * point_mm.homogeneous();
  if (!(clip.w() > 0)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  const double x = clip.x() / clip.w(), y = clip.y() / clip.w();
  return {(x + 1) / 2 * frame.width, (1 - y) / 2 * frame.height};
}

namespace {

const char* eglErrorName(EGLint error) {
  switch (error) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    default:
      return "unknown EGL error";
  }
}

std::string eglFailure(const std::string& what) {
  std::ostringstream out;
  out << what << " failed (" << eglErrorName(eglGetError()) << ")";
  return out.str();
}

bool hasExtension(const char* list, const char* name) {
  if (list == nullptr) return false;
  const std::size_t length = std::strlen(name);
  for (const char* at = list; (at = std::strstr(at, name)) != nullptr; at += length) {
    const bool starts = at == list || at[-1] == ' ';
    const bool ends = at[length] == '\0' || at[length] == ' ';
    if (starts && ends) return true;
  }
  return false;
}

/// A display with an OpenGL ES 3 context on it, or why not.
struct ContextAttempt {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  std::string failure;
};

ContextAttempt createContext(EGLDisplay display) {
  ContextAttempt attempt;
  if (display == EGL_NO_DISPLAY) {
    attempt.failure = eglFailure("eglGetPlatformDisplayEXT");
    return attempt;
  }
  EGLint major = 0, minor = 0;
  // Displays are per process in EGL: initialising one that another renderer uses is a no-op,
  // and a renderer never terminates it (that would end the other renderers' contexts too).
  if (!eglInitialize(display, &major, &minor)) {
    attempt.failure = eglFailure("eglInitialize");
    return attempt;
  }
  const char* extensions = eglQueryString(display, EGL_EXTENSIONS);
  if (!hasExtension(extensions, "EGL_KHR_surfaceless_context")) {
    attempt.failure = "no EGL_KHR_surfaceless_context (needed to draw without a surface)";
    return attempt;
  }
  if (!eglBindAPI(EGL_OPENGL_ES_API)) {
    attempt.failure = eglFailure("eglBindAPI(EGL_OPENGL_ES_API)");
    return attempt;
  }
  EGLConfig config = EGL_NO_CONFIG_KHR;
  if (!hasExtension(extensions, "EGL_KHR_no_config_context")) {
    const EGLint wanted[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_SURFACE_TYPE,
                             EGL_DONT_CARE, EGL_NONE};
    EGLint count = 0;
    if (!eglChooseConfig(display, wanted, &config, 1, &count) || count < 1) {
      attempt.failure = "no EGL config renders OpenGL ES 3";
      return attempt;
    }
  }
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0,
                                       EGL_NONE};
  const EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attributes);
  if (context == EGL_NO_CONTEXT) {
    attempt.failure = eglFailure("eglCreateContext(OpenGL ES 3.0)");
    return attempt;
  }
  attempt.display = display;
  attempt.context = context;
  return attempt;
}

/// Tries the surfaceless platform, then every device; throws RenderError naming what is
/// missing when none gives an OpenGL ES 3 context.
ContextAttempt openContext() {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  const bool surfaceless = hasExtension(client, "EGL_MESA_platform_surfaceless");
  const bool device = hasExtension(client, "EGL_EXT_platform_device") &&
                      hasExtension(client, "EGL_EXT_device_enumeration");
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if ((!surfaceless && !device) || get_display == nullptr) {
    throw RenderError(
        "no EGL display: the surfaceless (EGL_MESA_platform_surfaceless) and device "
        "(EGL_EXT_platform_device) platforms are unavailable (EGL client extensions: \"" +
        std::string(client != nullptr ? client : "") +
        "\"); install libegl-mesa0 and libgl1-mesa-dri, or a GPU driver's EGL");
  }
  std::vector<std::string> failures;
  if (surfaceless) {
    ContextAttempt attempt =
        createContext(get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr));
    if (attempt.context != EGL_NO_CONTEXT) return attempt;
    failures.push_back("surfaceless platform: " + attempt.failure);
  }
  if (device) {
    auto query_devices =
        reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    EGLint count = 0;
    std::vector<EGLDeviceEXT> devices(16);
    if (query_devices == nullptr ||
        !query_devices(static_cast<EGLint>(devices.size()), devices.data(), &count)) {
      failures.push_back(eglFailure("device platform: eglQueryDevicesEXT"));
      count = 0;
    } else if (count == 0) {
      failures.push_back("device platform: no EGL devices");
    }
    for (EGLint i = 0; i < count; ++i) {
      ContextAttempt attempt =
          createContext(get_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr));
      if (attempt.context != EGL_NO_CONTEXT) return attempt;
      failures.push_back("EGL device " + std::to_string(i) + ": " + attempt.failure);
    }
  }
  std::string message = "no OpenGL ES 3 context through EGL:";
  for (const auto& failure : failures) message += " " + failure + ";";
  message += " install libegl-mesa0 and libgl1-mesa-dri (Mesa's llvmpipe), or a GPU driver's EGL";
  throw RenderError(message);
}

GLuint compileShader(GLenum type, const char* source) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[1024] = {};
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    throw RenderError(std::string("render: shader does not compile: ") + log);
  }
  return shader;
}

constexpr const char* kVertexShader = R"(#version 300 es
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_color;
uniform mat4 u_view_proj;
out vec3 v_normal;
out vec4 v_color;
void main() {
  v_normal = a_normal;
  v_color = a_color;
  gl_Position = u_view_proj * vec4(a_position, 1.0);
}
)";

// Lambert on the interpolated normal: ambient, a key light and a weaker fill from the
// camera; alpha 0 draws the colour flat (the ink).
constexpr const char* kFragmentShader = R"(#version 300 es
precision highp float;
in vec3 v_normal;
in vec4 v_color;
uniform vec3 u_light;
uniform vec3 u_fill;
uniform vec3 u_weights;  // ambient, key, fill
out vec4 o_color;
void main() {
  vec3 n = normalize(v_normal);
  float lit = u_weights.x + u_weights.y * max(dot(n, u_light), 0.0) +
              u_weights.z * max(dot(n, u_fill), 0.0);
  float shade = mix(1.0, min(lit, 1.0), v_color.a);
  o_color = vec4(v_color.rgb * shade, 1.0);
}
)";

/// Makes the renderer's context current on this thread for a scope, then puts back
/// whatever was current before (usually nothing).
class CurrentContext {
 public:
  CurrentContext(EGLDisplay display, EGLContext context)
      : previous_display_(eglGetCurrentDisplay()),
        previous_context_(eglGetCurrentContext()),
        previous_draw_(eglGetCurrentSurface(EGL_DRAW)),
        previous_read_(eglGetCurrentSurface(EGL_READ)),
        display_(display) {
    eglBindAPI(EGL_OPENGL_ES_API);
    if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
      throw RenderError(eglFailure("render: eglMakeCurrent"));
  }
  ~CurrentContext() {
    if (previous_context_ != EGL_NO_CONTEXT && previous_display_ != EGL_NO_DISPLAY)
      eglMakeCurrent(previous_display_, previous_draw_, previous_read_, previous_context_);
    else
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  CurrentContext(const CurrentContext&) = delete;
  CurrentContext& operator=(const CurrentContext&) = delete;

 private:
  EGLDisplay previous_display_;
  EGLContext previous_context_;
  EGLSurface previous_draw_, previous_read_;
  EGLDisplay display_;
};

void checkGl(const char* what) {
  const GLenum error = glGetError();
  if (error != GL_NO_ERROR) {
    std::ostringstream out;
    out << "render: " << what << " failed (GL error 0x" << std::hex << error << ")";
    throw RenderError(out.str());
  }
}

}  // namespace

struct Renderer::Impl {
  RenderParams params;
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  std::string renderer_name;
  int samples = 1;
  GLuint program = 0, vao = 0, vertex_buffer = 0, index_buffer = 0;
  GLint view_proj_location = -1, light_location = -1, fill_location = -1, weights_location = -1;
  GLuint multisample_fbo = 0, multisample_color = 0, depth = 0;  // samples > 1
  GLuint resolve_fbo = 0, resolve_color = 0;                     // what is read back
  cv::Mat rgba;                                                  // read-back buffer

  void createResources();
  void deleteResources();
};

void Renderer::Impl::createResources() {
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  const auto* name = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  renderer_name = name != nullptr ? name : "";
  if (version == nullptr || std::strncmp(version, "OpenGL ES 3", 11) != 0) {
    throw RenderError(std::string("render: the EGL context is not OpenGL ES 3 (GL_VERSION \"") +
                      (version != nullptr ? version : "") + "\")");
  }
  const int width = params.width, height = params.height;
  GLint max_size = 0, max_samples = 0;
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  if (width > max_size || height > max_size) {
    throw RenderError("render: " + std::to_string(width) + "x" + std::to_string(height) +
                      " exceeds the driver's largest framebuffer (" + std::to_string(max_size) +
                      ")");
  }
  samples = std::clamp(params.samples, 1, std::max(1, static_cast<int>(max_samples)));

  const GLuint vertex = compileShader(GL_VERTEX_SHADER, kVertexShader);
  const GLuint fragment = compileShader(GL_FRAGMENT_SHADER, kFragmentShader);
  program = glCreateProgram();
  glAttachShader(program, vertex);
  glAttachShader(program, fragment);
  glLinkProgram(program);
  glDeleteShader(vertex);
  glDeleteShader(fragment);
  GLint linked = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &linked);
  if (linked != GL_TRUE) throw RenderError("render: the shader program does not link");
  view_proj_location = glGetUniformLocation(program, "u_view_proj");
  light_location = glGetUniformLocation(program, "u_light");
  fill_location = glGetUniformLocation(program, "u_fill");
  weights_location = glGetUniformLocation(program, "u_weights");

  glGenVertexArrays(1, &vao);
  glGenBuffers(1, &vertex_buffer);
  glGenBuffers(1, &index_buffer);
  glBindVertexArray(vao);
  glBindBuffer(GL_ARRAY_BUFFER, vertex_buffer);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, index_buffer);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(gl::Vertex),
                        reinterpret_cast<const void*>(offsetof(gl::Vertex, position)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(gl::Vertex),
                        reinterpret_cast<const void*>(offsetof(gl::Vertex, normal)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(gl::Vertex),
                        reinterpret_cast<const void*>(offsetof(gl::Vertex, color)));
  glBindVertexArray(0);

  // Single-sample target (read back); with MSAA a multisampled one drawn into and resolved.
  glGenFramebuffers(1, &resolve_fbo);
  glGenRenderbuffers(1, &resolve_color);
  glBindRenderbuffer(GL_RENDERBUFFER, resolve_color);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolve_color);
  glGenRenderbuffers(1, &depth);
  if (samples > 1) {
    glBindRenderbuffer(GL_RENDERBUFFER, depth);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT24, width, height);
    glGenFramebuffers(1, &multisample_fbo);
    glGenRenderbuffers(1, &multisample_color);
    glBindRenderbuffer(GL_RENDERBUFFER, multisample_color);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, width, height);
    glBindFramebuffer(GL_FRAMEBUFFER, multisample_fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                              multisample_color);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw RenderError("render: the multisampled framebuffer is incomplete");
  } else {
    glBindRenderbuffer(GL_RENDERBUFFER, depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw RenderError("render: the framebuffer is incomplete");
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glBindRenderbuffer(GL_RENDERBUFFER, 0);
  checkGl("creating the framebuffers");
  rgba.create(height, width, CV_8UC4);
}

void Renderer::Impl::deleteResources() {
  if (program != 0) glDeleteProgram(program);
  if (vao != 0) glDeleteVertexArrays(1, &vao);
  const GLuint buffers[] = {vertex_buffer, index_buffer};
  glDeleteBuffers(2, buffers);
  const GLuint framebuffers[] = {multisample_fbo, resolve_fbo};
  glDeleteFramebuffers(2, framebuffers);
  const GLuint renderbuffers[] = {multisample_color, depth, resolve_color};
  glDeleteRenderbuffers(3, renderbuffers);
}

Renderer::Renderer(const RenderParams& params) : impl_(std::make_unique<Impl>()) {
  if (params.width <= 0 || params.height <= 0)
    throw RenderError("render: the frame size must be positive");
  impl_->params = params;
  const ContextAttempt attempt = openContext();
  impl_->display = attempt.display;
  impl_->context = attempt.context;
  try {
    CurrentContext current(impl_->display, impl_->context);
    impl_->createResources();
  } catch (...) {
    try {
      CurrentContext current(impl_->display, impl_->context);
      impl_->deleteResources();
    } catch (const RenderError&) {
      // Its objects go with the context.
    }
    eglDestroyContext(impl_->display, impl_->context);
    throw;
  }
}

Renderer::~Renderer() {
  if (impl_ == nullptr || impl_->context == EGL_NO_CONTEXT) return;
  try {
    CurrentContext current(impl_->display, impl_->context);
    impl_->deleteResources();
  } catch (const RenderError&) {
    // The context is going anyway; its objects go with it.
  }
  eglDestroyContext(impl_->display, impl_->context);
}

std::string Renderer::rendererName() const { return impl_->renderer_name; }

cv::Mat Renderer::render(const Scene& scene, const Camera& camera) {
  Impl& impl = *impl_;
  const cv::Size size(impl.params.width, impl.params.height);
  const gl::Mesh mesh = gl::buildMesh(scene, impl.params.palette);
  const Eigen::Matrix4f view_proj = gl::viewProjection(camera, size).cast<float>();
  const gl::Lighting lighting = gl::lighting(camera);
  const Eigen::Vector3f light = lighting.key.cast<float>(), fill = lighting.fill.cast<float>();

  CurrentContext current(impl.display, impl.context);
  glBindFramebuffer(GL_FRAMEBUFFER, impl.samples > 1 ? impl.multisample_fbo : impl.resolve_fbo);
  glViewport(0, 0, size.width, size.height);
  const cv::Scalar& background = impl.params.background;
  glClearColor(static_cast<float>(background[2] / 255), static_cast<float>(background[1] / 255),
               static_cast<float>(background[0] / 255), 1.0f);
  glClearDepthf(1.0f);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glDisable(GL_DITHER);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  glUseProgram(impl.program);
  glUniformMatrix4fv(impl.view_proj_location, 1, GL_FALSE, view_proj.data());  // column-major
  glUniform3f(impl.light_location, light.x(), light.y(), light.z());
  glUniform3f(impl.fill_location, fill.x(), fill.y(), fill.z());
  glUniform3f(impl.weights_location, static_cast<float>(lighting.ambient),
              static_cast<float>(lighting.key_weight), static_cast<float>(lighting.fill_weight));
  glBindVertexArray(impl.vao);
  glBindBuffer(GL_ARRAY_BUFFER, impl.vertex_buffer);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.vertices.size() * sizeof(gl::Vertex)),
               mesh.vertices.data(), GL_STREAM_DRAW);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
               mesh.indices.data(), GL_STREAM_DRAW);
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(mesh.solid_indices), GL_UNSIGNED_INT, nullptr);
  const std::size_t ink_indices = mesh.indices.size() - mesh.solid_indices;
  if (ink_indices > 0) {
    // On the board's face (0.2 mm above it), pulled a little further toward the camera.
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(-1.0f, -2.0f);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(ink_indices), GL_UNSIGNED_INT,
                   reinterpret_cast<const void*>(mesh.solid_indices * sizeof(std::uint32_t)));
    glDisable(GL_POLYGON_OFFSET_FILL);
  }
  glBindVertexArray(0);

  if (impl.samples > 1) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, impl.multisample_fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, impl.resolve_fbo);
    glBlitFramebuffer(0, 0, size.width, size.height, 0, 0, size.width, size.height,
                      GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, impl.resolve_fbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, size.width, size.height, GL_RGBA, GL_UNSIGNED_BYTE, impl.rgba.data);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  checkGl("drawing the frame");

  // GL rows run bottom-up.
  cv::Mat bgr;
  cv::cvtColor(impl.rgba, bgr, cv::COLOR_RGBA2BGR);
  cv::flip(bgr, bgr, 0);
  return bgr;
}

}  // namespace shufa::render
