/* A Cyclone DDS reader of geometry_msgs PoseStamped, built from idl/sextant.idl by Cyclone's
 * idlc: the other side of the interop test. Prints "ready" once its reader exists, then one
 * line per sample:
 *   <frame_id> <sec> <nanosec> <px> <py> <pz> <qx> <qy> <qz> <qw>
 * and exits 0 after <count> samples, 1 when <timeout_s> passes first, 2 on bad use.
 * Usage: cyclone_pose_listener <domain> <topic> <count> <timeout_s> [reliable|best_effort]
 * Configure Cyclone with CYCLONEDDS_URI (config/dds/cyclone-loopback.xml). */
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sextant.h"

int main(int argc, char** argv) {
  if (argc != 5 && argc != 6) {
    fprintf(stderr, "usage: %s <domain> <topic> <count> <timeout_s> [reliable|best_effort]\n",
            argv[0]);
    return 2;
  }
  const int best_effort = argc == 6 && strcmp(argv[5], "best_effort") == 0;
  if (argc == 6 && !best_effort && strcmp(argv[5], "reliable") != 0) {
    fprintf(stderr, "unknown reliability '%s'\n", argv[5]);
    return 2;
  }
  const dds_domainid_t domain = (dds_domainid_t)strtoul(argv[1], NULL, 10);
  const char* topic_name = argv[2];
  const long count = strtol(argv[3], NULL, 10);
  const double timeout_s = strtod(argv[4], NULL);

  const dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(participant));
    return 2;
  }
  const dds_entity_t topic = dds_create_topic(
      participant, &geometry_msgs_msg_dds__PoseStamped__desc, topic_name, NULL, NULL);
  if (topic < 0) {
    fprintf(stderr, "dds_create_topic: %s\n", dds_strretcode(topic));
    return 2;
  }
  /* Volatile, no deadline: what Sextant's pose writer offers covers it. Reliable by default, as
     ROS 2's default subscriptions are; best effort as its SensorDataQoS is. */
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, best_effort ? DDS_RELIABILITY_BEST_EFFORT : DDS_RELIABILITY_RELIABLE,
                       DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t reader = dds_create_reader(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  if (reader < 0) {
    fprintf(stderr, "dds_create_reader: %s\n", dds_strretcode(reader));
    return 2;
  }
  const dds_entity_t waitset = dds_create_waitset(participant);
  const dds_entity_t readable = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(waitset, readable, reader);
  printf("ready\n");
  fflush(stdout);

  const dds_time_t deadline = dds_time() + (dds_duration_t)(timeout_s * 1e9);
  long received = 0;
  while (received < count) {
    if (dds_waitset_wait_until(waitset, NULL, 0, deadline) <= 0) break;
    void* samples[1] = {NULL}; /* NULL: Cyclone loans the sample */
    dds_sample_info_t infos[1];
    while (received < count) {
      const dds_return_t n = dds_take(reader, samples, infos, 1, 1);
      if (n <= 0) break;
      if (infos[0].valid_data) {
        const geometry_msgs_msg_dds__PoseStamped_* m = samples[0];
        printf("%s %d %u %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", m->header.frame_id,
               (int)m->header.stamp.sec, (unsigned)m->header.stamp.nanosec, m->pose.position.x,
               m->pose.position.y, m->pose.position.z, m->pose.orientation.x, m->pose.orientation.y,
               m->pose.orientation.z, m->pose.orientation.w);
        fflush(stdout);
        ++received;
      }
      dds_return_loan(reader, samples, n);
    }
  }
  dds_delete(participant);
  if (received < count) {
    fprintf(stderr, "timeout: %ld of %ld samples in %.1f s\n", received, count, timeout_s);
    return 1;
  }
  return 0;
}
