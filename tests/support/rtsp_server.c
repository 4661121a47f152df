/* A real RTSP server for tests, on gst-rtsp-server:
 *   rtsp_server PORT PATH [FILE]
 * serves rtsp://127.0.0.1:PORT/PATH: FILE decoded and re-encoded as H.264, or without FILE a live
 * test pattern of 768x576 at 25 fps. PORT 0 picks a free port. Prints "ready PORT" on stdout once
 * it listens; exits 0 on SIGTERM or SIGINT, 1 when it cannot listen. One pipeline is shared by all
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

int main(int argc, char** argv) {
  gst_init(&argc, &argv);
  if (argc < 3 || argc > 4) {
    fprintf(stderr, "usage: rtsp_server PORT PATH [FILE]\n");
    return 2;
  }
  const char* port = argv[1];
  char mount[256];
  snprintf(mount, sizeof mount, "/%s", argv[2][0] == '/' ? argv[2] + 1 : argv[2]);

  static const char kEncode[] =
      "x264enc tune=zerolatency speed-preset=ultrafast key-int-max=10 ! rtph264pay name=pay0 pt=96";
  gchar* launch;
  if (argc == 4) {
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
  GstRTSPServer* server = gst_rtsp_server_new();
  gst_rtsp_server_set_address(server, "127.0.0.1");
  gst_rtsp_server_set_service(server, port);
  GstRTSPMediaFactory* factory = gst_rtsp_media_factory_new();
  gst_rtsp_media_factory_set_launch(factory, launch);
  gst_rtsp_media_factory_set_shared(factory, TRUE);
  GstRTSPMountPoints* mounts = gst_rtsp_server_get_mount_points(server);
  gst_rtsp_mount_points_add_factory(mounts, mount, factory);
  g_object_unref(mounts);
  g_free(launch);

  if (gst_rtsp_server_attach(server, NULL) == 0) {
    fprintf(stderr, "rtsp_server: cannot listen on 127.0.0.1:%s\n", port);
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
