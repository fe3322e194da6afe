/* A ROS 2 node's side of Sextant's ROS topics, in Cyclone DDS (types from idl/sextant.idl by
 * idlc): what a pose subscriber, a tf2 listener, a diagnostics monitor, RViz's map display,
 * RViz's "2D Pose Estimate" and a robot's odometry would do on the wire. Prints "ready" once its
 * endpoints exist.
 *
 *   cyclone_ros_peer <domain> pose <topic> <count> <timeout_s> [reliable|best_effort]
 *       one line per PoseStamped: <frame_id> <sec> <nanosec> <px> <py> <pz> <qx> <qy> <qz> <qw>
 *       (volatile; reliable as ROS 2's default subscriptions, best effort as SensorDataQoS)
 *
 *   cyclone_ros_peer <domain> tf <topic> <count> <timeout_s>
 *       one line per transform: <parent> <child> <sec> <nanosec> <tx> <ty> <tz> <qx> <qy> <qz> <qw>
 *       (rt/tf: reliable volatile, as tf2_ros; rt/tf_static: reliable transient local)
 *   cyclone_ros_peer <domain> diagnostics <count> <timeout_s>
 *       one line per status: <level> <name>|<message>|<hardware_id>|key=value;key=value;...
 *   cyclone_ros_peer <domain> cloud <topic> <timeout_s>
 *       the first PointCloud2 (transient local): <frame_id> <width> <height> <point_step>
 *       <fields as name:offset:datatype,...> <x0> <y0> <z0> <x_last> <y_last> <z_last>
 *   cyclone_ros_peer <domain> latched-pose <topic> <timeout_s>
 *       the first PoseWithCovarianceStamped of a transient-local reader: <sec> <nanosec> <x> <y>
 * <z> cyclone_ros_peer <domain> odom <odom> <base> <rate_hz> <seconds> <tx> <ty> <tz> <qx> <qy>
 * <qz> <qw> publishes that odom -> base transform on rt/tf, stamped now, at rate_hz
 * cyclone_ros_peer <domain> initialpose <frame_id> <timeout_s> <x> <y> <z> <qx> <qy> <qz> <qw>
 * waits for a reader of rt/initialpose, sends one pose (reliable), waits for its ack
 *
 * Exit codes: 0 done, 1 timeout, 2 bad use. Configure Cyclone with CYCLONEDDS_URI. */
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sextant.h"

static int Usage(const char* program) {
  fprintf(stderr,
          "usage: %s <domain> pose <topic> <count> <timeout_s> [reliable|best_effort]\n"
          "       %s <domain> tf <topic> <count> <timeout_s>\n"
          "       %s <domain> diagnostics <count> <timeout_s>\n"
          "       %s <domain> cloud <topic> <timeout_s>\n"
          "       %s <domain> latched-pose <topic> <timeout_s>\n"
          "       %s <domain> odom <odom> <base> <rate_hz> <seconds> <tx> <ty> <tz> <qx> <qy> <qz> "
          "<qw>\n"
          "       %s <domain> initialpose <frame_id> <timeout_s> <x> <y> <z> <qx> <qy> <qz> <qw>\n",
          program, program, program, program, program, program, program);
  return 2;
}

static void Ready(void) {
  printf("ready\n");
  fflush(stdout);
}

static dds_entity_t Check(dds_entity_t entity, const char* what) {
  if (entity < 0) {
    fprintf(stderr, "%s: %s\n", what, dds_strretcode(entity));
    exit(2);
  }
  return entity;
}

static dds_entity_t Reader(dds_entity_t participant, const dds_topic_descriptor_t* type,
                           const char* topic_name, int transient_local, int best_effort) {
  const dds_entity_t topic =
      Check(dds_create_topic(participant, type, topic_name, NULL, NULL), "dds_create_topic");
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, best_effort ? DDS_RELIABILITY_BEST_EFFORT : DDS_RELIABILITY_RELIABLE,
                       DDS_SECS(1));
  dds_qset_durability(qos,
                      transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t reader =
      Check(dds_create_reader(participant, topic, qos, NULL), "dds_create_reader");
  dds_delete_qos(qos);
  return reader;
}

/* A reliable writer, as robot_state_publisher, most odometry nodes and RViz publish. */
static dds_entity_t ReliableWriter(dds_entity_t participant, const dds_topic_descriptor_t* type,
                                   const char* topic_name) {
  const dds_entity_t topic =
      Check(dds_create_topic(participant, type, topic_name, NULL, NULL), "dds_create_topic");
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  const dds_entity_t writer =
      Check(dds_create_writer(participant, topic, qos, NULL), "dds_create_writer");
  dds_delete_qos(qos);
  return writer;
}

/* Calls print(sample) for each valid sample until `count` or the deadline; returns how many. */
static long Take(dds_entity_t participant, dds_entity_t reader, long count, double timeout_s,
                 long (*print)(const void* sample)) {
  const dds_entity_t waitset = dds_create_waitset(participant);
  const dds_entity_t readable = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(waitset, readable, reader);
  Ready();
  const dds_time_t deadline = dds_time() + (dds_duration_t)(timeout_s * 1e9);
  long received = 0;
  while (received < count) {
    if (dds_waitset_wait_until(waitset, NULL, 0, deadline) <= 0) break;
    void* samples[1] = {NULL}; /* NULL: Cyclone loans the sample */
    dds_sample_info_t infos[1];
    while (received < count) {
      const dds_return_t n = dds_take(reader, samples, infos, 1, 1);
      if (n <= 0) break;
      if (infos[0].valid_data) received += print(samples[0]);
      dds_return_loan(reader, samples, n);
    }
  }
  return received;
}

static long PrintPoseStamped(const void* sample) {
  const geometry_msgs_msg_dds__PoseStamped_* m = sample;
  printf("%s %d %u %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", m->header.frame_id,
         (int)m->header.stamp.sec, (unsigned)m->header.stamp.nanosec, m->pose.position.x,
         m->pose.position.y, m->pose.position.z, m->pose.orientation.x, m->pose.orientation.y,
         m->pose.orientation.z, m->pose.orientation.w);
  fflush(stdout);
  return 1;
}

static long PrintTransforms(const void* sample) {
  const tf2_msgs_msg_dds__TFMessage_* m = sample;
  for (uint32_t i = 0; i < m->transforms._length; ++i) {
    const geometry_msgs_msg_dds__TransformStamped_* t = &m->transforms._buffer[i];
    printf("%s %s %d %u %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", t->header.frame_id,
           t->child_frame_id, (int)t->header.stamp.sec, (unsigned)t->header.stamp.nanosec,
           t->transform.translation.x, t->transform.translation.y, t->transform.translation.z,
           t->transform.rotation.x, t->transform.rotation.y, t->transform.rotation.z,
           t->transform.rotation.w);
  }
  fflush(stdout);
  return (long)m->transforms._length;
}

static long PrintDiagnostics(const void* sample) {
  const diagnostic_msgs_msg_dds__DiagnosticArray_* m = sample;
  for (uint32_t i = 0; i < m->status._length; ++i) {
    const diagnostic_msgs_msg_dds__DiagnosticStatus_* s = &m->status._buffer[i];
    printf("%u %s|%s|%s|", (unsigned)s->level, s->name, s->message, s->hardware_id);
    for (uint32_t k = 0; k < s->values._length; ++k) {
      printf("%s=%s;", s->values._buffer[k].key, s->values._buffer[k].value);
    }
    printf("\n");
  }
  fflush(stdout);
  return (long)m->status._length;
}

static long PrintCloud(const void* sample) {
  const sensor_msgs_msg_dds__PointCloud2_* m = sample;
  printf("%s %u %u %u ", m->header.frame_id, (unsigned)m->width, (unsigned)m->height,
         (unsigned)m->point_step);
  for (uint32_t i = 0; i < m->fields._length; ++i) {
    const sensor_msgs_msg_dds__PointField_* f = &m->fields._buffer[i];
    printf("%s%s:%u:%u", i ? "," : "", f->name, (unsigned)f->offset, (unsigned)f->datatype);
  }
  float first[3] = {0, 0, 0}, last[3] = {0, 0, 0};
  if (m->width > 0 && m->data._length >= (uint64_t)m->width * m->point_step &&
      m->point_step >= 12) {
    memcpy(first, m->data._buffer, sizeof first);
    memcpy(last, m->data._buffer + (size_t)(m->width - 1) * m->point_step, sizeof last);
  }
  printf(" %.9g %.9g %.9g %.9g %.9g %.9g\n", first[0], first[1], first[2], last[0], last[1],
         last[2]);
  fflush(stdout);
  return 1;
}

static long PrintPose(const void* sample) {
  const geometry_msgs_msg_dds__PoseWithCovarianceStamped_* m = sample;
  printf("%d %u %.17g %.17g %.17g\n", (int)m->header.stamp.sec, (unsigned)m->header.stamp.nanosec,
         m->pose.pose.position.x, m->pose.pose.position.y, m->pose.pose.position.z);
  fflush(stdout);
  return 1;
}

static void StampNow(builtin_interfaces_msg_dds__Time_* stamp) {
  struct timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  stamp->sec = (int32_t)now.tv_sec;
  stamp->nanosec = (uint32_t)now.tv_nsec;
}

static int PublishOdometry(dds_entity_t participant, char** argv) {
  const double rate_hz = strtod(argv[5], NULL), seconds = strtod(argv[6], NULL);
  if (!(rate_hz > 0)) return 2;
  const dds_entity_t writer =
      ReliableWriter(participant, &tf2_msgs_msg_dds__TFMessage__desc, "rt/tf");
  geometry_msgs_msg_dds__TransformStamped_ t;
  memset(&t, 0, sizeof t);
  t.header.frame_id = argv[3];
  t.child_frame_id = argv[4];
  t.transform.translation.x = strtod(argv[7], NULL);
  t.transform.translation.y = strtod(argv[8], NULL);
  t.transform.translation.z = strtod(argv[9], NULL);
  t.transform.rotation.x = strtod(argv[10], NULL);
  t.transform.rotation.y = strtod(argv[11], NULL);
  t.transform.rotation.z = strtod(argv[12], NULL);
  t.transform.rotation.w = strtod(argv[13], NULL);
  tf2_msgs_msg_dds__TFMessage_ message;
  message.transforms._maximum = message.transforms._length = 1;
  message.transforms._buffer = &t;
  message.transforms._release = false;
  Ready();
  const long total = (long)(rate_hz * seconds);
  for (long i = 0; i < total; ++i) {
    StampNow(&t.header.stamp);
    if (dds_write(writer, &message) < 0) return 1;
    dds_sleepfor((dds_duration_t)(1e9 / rate_hz));
  }
  return 0;
}

static int PublishInitialPose(dds_entity_t participant, char** argv) {
  const double timeout_s = strtod(argv[4], NULL);
  const dds_entity_t writer = ReliableWriter(
      participant, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, "rt/initialpose");
  Ready();
  const dds_time_t deadline = dds_time() + (dds_duration_t)(timeout_s * 1e9);
  dds_publication_matched_status_t matched;
  for (;;) {
    dds_get_publication_matched_status(writer, &matched);
    if (matched.current_count > 0) break;
    if (dds_time() > deadline) {
      fprintf(stderr, "timeout: no reader of rt/initialpose\n");
      return 1;
    }
    dds_sleepfor(DDS_MSECS(20));
  }
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ m;
  memset(&m, 0, sizeof m);
  m.header.frame_id = argv[3];
  StampNow(&m.header.stamp);
  m.pose.pose.position.x = strtod(argv[5], NULL);
  m.pose.pose.position.y = strtod(argv[6], NULL);
  m.pose.pose.position.z = strtod(argv[7], NULL);
  m.pose.pose.orientation.x = strtod(argv[8], NULL);
  m.pose.pose.orientation.y = strtod(argv[9], NULL);
  m.pose.pose.orientation.z = strtod(argv[10], NULL);
  m.pose.pose.orientation.w = strtod(argv[11], NULL);
  m.pose.covariance[0] = m.pose.covariance[7] = 0.25; /* RViz's defaults: 0.5 m, 0.26 rad */
  m.pose.covariance[35] = 0.068;
  if (dds_write(writer, &m) < 0) return 1;
  if (dds_wait_for_acks(writer, DDS_SECS(5)) < 0) {
    fprintf(stderr, "timeout: the initial pose was not acknowledged\n");
    return 1;
  }
  printf("sent\n");
  fflush(stdout);
  return 0;
}

int main(int argc, char** argv) {
  if (argc < 3) return Usage(argv[0]);
  const dds_domainid_t domain = (dds_domainid_t)strtoul(argv[1], NULL, 10);
  const char* mode = argv[2];
  const dds_entity_t participant =
      Check(dds_create_participant(domain, NULL, NULL), "dds_create_participant");
  int code = 2;
  if (strcmp(mode, "pose") == 0 && (argc == 6 || argc == 7)) {
    const int best_effort = argc == 7 && strcmp(argv[6], "best_effort") == 0;
    if (argc == 7 && !best_effort && strcmp(argv[6], "reliable") != 0) {
      dds_delete(participant);
      return Usage(argv[0]);
    }
    const long count = strtol(argv[4], NULL, 10);
    const dds_entity_t reader =
        Reader(participant, &geometry_msgs_msg_dds__PoseStamped__desc, argv[3], 0, best_effort);
    code =
        Take(participant, reader, count, strtod(argv[5], NULL), PrintPoseStamped) >= count ? 0 : 1;
  } else if (strcmp(mode, "tf") == 0 && argc == 6) {
    const long count = strtol(argv[4], NULL, 10);
    const int is_static = strstr(argv[3], "tf_static") != NULL;
    const dds_entity_t reader =
        Reader(participant, &tf2_msgs_msg_dds__TFMessage__desc, argv[3], is_static, 0);
    code =
        Take(participant, reader, count, strtod(argv[5], NULL), PrintTransforms) >= count ? 0 : 1;
  } else if (strcmp(mode, "diagnostics") == 0 && argc == 5) {
    const long count = strtol(argv[3], NULL, 10);
    const dds_entity_t reader = Reader(participant, &diagnostic_msgs_msg_dds__DiagnosticArray__desc,
                                       "rt/diagnostics", 0, 0);
    code =
        Take(participant, reader, count, strtod(argv[4], NULL), PrintDiagnostics) >= count ? 0 : 1;
  } else if (strcmp(mode, "cloud") == 0 && argc == 5) {
    const dds_entity_t reader =
        Reader(participant, &sensor_msgs_msg_dds__PointCloud2__desc, argv[3], 1, 0);
    code = Take(participant, reader, 1, strtod(argv[4], NULL), PrintCloud) >= 1 ? 0 : 1;
  } else if (strcmp(mode, "latched-pose") == 0 && argc == 5) {
    const dds_entity_t reader =
        Reader(participant, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, argv[3], 1, 0);
    code = Take(participant, reader, 1, strtod(argv[4], NULL), PrintPose) >= 1 ? 0 : 1;
  } else if (strcmp(mode, "odom") == 0 && argc == 14) {
    code = PublishOdometry(participant, argv);
  } else if (strcmp(mode, "initialpose") == 0 && argc == 12) {
    code = PublishInitialPose(participant, argv);
  } else {
    dds_delete(participant);
    return Usage(argv[0]);
  }
  if (code == 1) fprintf(stderr, "%s: timeout or failure\n", mode);
  dds_delete(participant);
  return code;
}
