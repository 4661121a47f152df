/* A real RTSP server for tests, and the compose demo's simulated camera, on gst-rtsp-server:
 *   rtsp_server PORT PATH [FILE]
 *   rtsp_server PORT PATH --raw WIDTHxHEIGHT FPS
 * serves rtsp://127.0.0.1:PORT/PATH: FILE decoded and re-encoded as H.264; without FILE a live
 * test pattern of 768x576 at 25 fps; with --raw, the raw BGR frames (3 x WIDTH x HEIGHT bytes
 * each) read from stdin, such as `campos simulate --stream CAMERA` writes them. PORT 0 picks a
 * free port; the environment variable RTSP_ADDRESS changes the address it listens on (0.0.0.0
 * in a container), and RTSP_AUTH=USER:PASSWORD makes it ask for those credentials (HTTP Basic: a
 * client without them gets 401 Unauthorized). Prints "ready PORT" on stdout once it listens; exits 0 on SIGTERM or SIGINT,
 * or when stdin ends with --raw, and 1 when it cannot listen. One pipeline is shared by all
 * clients. */
#include <glib-unix.h>
#include <gst/gst.h>
#include <gst/rtsp-server/rtsp-server.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static gboolean Quit(gpointer loop) {
  g_main_loop_quit((GMainLoop*)loop);
  return G_SOURCE_REMOVE;
}

/* --raw: frames from stdin into the media's appsrc, one whole frame each time it asks, so that a
 * media made again (after every client left) still starts at a frame boundary. */
typedef struct {
  int width, height, fps;
  GMainLoop* loop;
} RawSource;

typedef struct {
  RawSource* source;
  guint64 count; /* frames pushed into this media */
} RawMedia;

static void NeedData(GstElement* appsrc, guint length, gpointer data) {
  (void)length;
  RawMedia* media = (RawMedia*)data;
  const RawSource* source = media->source;
  const gsize bytes = (gsize)source->width * (gsize)source->height * 3;
  GstBuffer* buffer = gst_buffer_new_allocate(NULL, bytes, NULL);
  GstMapInfo map;
  gst_buffer_map(buffer, &map, GST_MAP_WRITE);
  const size_t got = fread(map.data, 1, bytes, stdin);
  gst_buffer_unmap(buffer, &map);
  if (got != bytes) {
    gst_buffer_unref(buffer);
    GstFlowReturn ignored;
    g_signal_emit_by_name(appsrc, "end-of-stream", &ignored);
    g_idle_add(Quit, source->loop); /* the frames' writer is gone */
    return;
  }
  GST_BUFFER_PTS(buffer) = gst_util_uint64_scale(media->count, GST_SECOND, (guint64)source->fps);
  GST_BUFFER_DURATION(buffer) = gst_util_uint64_scale(1, GST_SECOND, (guint64)source->fps);
  ++media->count;
  GstFlowReturn flow;
  g_signal_emit_by_name(appsrc, "push-buffer", buffer, &flow);
  gst_buffer_unref(buffer);
}

static void FreeRawMedia(gpointer data, GClosure* closure) {
  (void)closure;
  g_free(data);
}

static void ConfigureRawMedia(GstRTSPMediaFactory* factory, GstRTSPMedia* media, gpointer data) {
  (void)factory;
  RawSource* source = (RawSource*)data;
  GstElement* element = gst_rtsp_media_get_element(media);
  GstElement* appsrc = gst_bin_get_by_name_recurse_up(GST_BIN(element), "raw");
  GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "BGR", "width",
                                      G_TYPE_INT, source->width, "height", G_TYPE_INT,
                                      source->height, "framerate", GST_TYPE_FRACTION, source->fps,
                                      1, NULL);
  g_object_set(appsrc, "caps", caps, "format", GST_FORMAT_TIME, "is-live", TRUE, NULL);
  gst_caps_unref(caps);
  RawMedia* raw = g_new0(RawMedia, 1);
  raw->source = source;
  g_signal_connect_data(appsrc, "need-data", G_CALLBACK(NeedData), raw, FreeRawMedia, 0);
  gst_object_unref(appsrc);
  gst_object_unref(element);
}

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  RawSource raw = {0, 0, 0, NULL};
  const int raw_form = argc == 6 && strcmp(argv[3], "--raw") == 0;
  if (raw_form && (sscanf(argv[4], "%dx%d", &raw.width, &raw.height) != 2 || raw.width < 16 ||
                   raw.height < 16 || (raw.fps = atoi(argv[5])) < 1 || raw.fps > 240)) {
    fprintf(stderr, "rtsp_server: --raw needs WIDTHxHEIGHT (16 or more a side) and FPS (1-240)\n");
    return 2;
  }
  if (!raw_form && (argc < 3 || argc > 4)) {
    fprintf(stderr, "usage: rtsp_server PORT PATH [FILE | --raw WIDTHxHEIGHT FPS]\n");
    return 2;
  }
  const char* port = argv[1];
  char mount[256];
  snprintf(mount, sizeof mount, "/%s", argv[2][0] == '/' ? argv[2] + 1 : argv[2]);

  static const char kEncode[] =
      "x264enc tune=zerolatency speed-preset=ultrafast key-int-max=10 ! rtph264pay name=pay0 pt=96";
  gchar* launch;
  if (raw_form) {
    launch = g_strdup_printf(
        "( appsrc name=raw ! videoconvert ! video/x-raw,format=I420 ! %s )", kEncode);
  } else if (argc == 4) {
    gchar* location = g_strescape(argv[3], NULL);
    launch = g_strdup_printf("( filesrc location=\"%s\" ! decodebin ! videoconvert ! %s )",
                             location, kEncode);
    g_free(location);
  } else {
    launch = g_strdup_printf(
        "( videotestsrc is-live=true pattern=ball ! video/x-raw,width=768,height=576,"
        "framerate=25/1 ! videoconvert ! %s )",
        kEncode);
  }

  GMainLoop* loop = g_main_loop_new(NULL, FALSE);
  raw.loop = loop;
  const char* address = getenv("RTSP_ADDRESS");
  if (address == NULL || address[0] == '\0') address = "127.0.0.1";
  GstRTSPServer* server = gst_rtsp_server_new();
  gst_rtsp_server_set_address(server, address);
  gst_rtsp_server_set_service(server, port);
  GstRTSPMediaFactory* factory = gst_rtsp_media_factory_new();
  gst_rtsp_media_factory_set_launch(factory, launch);
  gst_rtsp_media_factory_set_shared(factory, TRUE);
  if (raw_form) {
    g_signal_connect(factory, "media-configure", G_CALLBACK(ConfigureRawMedia), &raw);
  }
  const char* credentials = getenv("RTSP_AUTH");
  if (credentials != NULL && credentials[0] != '\0') {
    const char* colon = strchr(credentials, ':');
    if (colon == NULL) {
      fprintf(stderr, "rtsp_server: RTSP_AUTH must be USER:PASSWORD\n");
      return 2;
    }
    gchar* user = g_strndup(credentials, (gsize)(colon - credentials));
    GstRTSPAuth* auth = gst_rtsp_auth_new();
    GstRTSPToken* token =
        gst_rtsp_token_new(GST_RTSP_TOKEN_MEDIA_FACTORY_ROLE, G_TYPE_STRING, "user", NULL);
    gchar* basic = gst_rtsp_auth_make_basic(user, colon + 1);
    gst_rtsp_auth_add_basic(auth, basic, token);
    g_free(basic);
    g_free(user);
    gst_rtsp_token_unref(token);
    gst_rtsp_server_set_auth(server, auth);
    g_object_unref(auth);
    gst_rtsp_media_factory_add_role(factory, "user", GST_RTSP_PERM_MEDIA_FACTORY_ACCESS,
                                    G_TYPE_BOOLEAN, TRUE, GST_RTSP_PERM_MEDIA_FACTORY_CONSTRUCT,
                                    G_TYPE_BOOLEAN, TRUE, NULL);
  }
  GstRTSPMountPoints* mounts = gst_rtsp_server_get_mount_points(server);
  gst_rtsp_mount_points_add_factory(mounts, mount, factory);
  g_object_unref(mounts);
  g_free(launch);

  if (gst_rtsp_server_attach(server, NULL) == 0) {
    fprintf(stderr, "rtsp_server: cannot listen on %s:%s\n", address, port);
    return 1;
  }
  g_unix_signal_add(SIGTERM, Quit, loop);
  g_unix_signal_add(SIGINT, Quit, loop);
  printf("ready %d\n", gst_rtsp_server_get_bound_port(server));
  fflush(stdout);

  g_main_loop_run(loop);
  g_object_unref(server);
  g_main_loop_unref(loop);
  return 0;
}
