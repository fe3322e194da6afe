#!/usr/bin/env bash
# Makes a keystore and one enclave the way SROS2 makes them (`ros2 security create_keystore`
# and `create_enclave`), with the openssl command line instead of Python's cryptography: the
# same layout, relative links, EC prime256v1 keys, and S/MIME (detached, text) documents. The
# tests read it with Sextant, as a keystore made on a ROS 2 machine.
#   make_sros2_keystore.sh KEYSTORE ENCLAVE_NAME DOMAIN [PUBLISH_TOPIC...]
set -euo pipefail
keystore=$1 enclave=$2 domain=$3
shift 3
mkdir -p "$keystore"/{public,private,enclaves}
cd "$keystore"
openssl ecparam -name prime256v1 -genkey -noout -out private/ca.key.pem 2> /dev/null
openssl req -new -x509 -sha256 -key private/ca.key.pem -out public/ca.cert.pem -days 3650 \
  -subj "/CN=sros2testCA" -addext "basicConstraints=critical,CA:TRUE,pathlen:1" 2> /dev/null
for role in identity_ca permissions_ca; do
  ln -s ca.cert.pem "public/$role.cert.pem"
  ln -s ca.key.pem "private/$role.key.pem"
done
cat > enclaves/governance.xml <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
openssl smime -sign -text -in enclaves/governance.xml -out enclaves/governance.p7s \
  -signer public/permissions_ca.cert.pem -inkey private/permissions_ca.key.pem
dir=enclaves${enclave}
mkdir -p "$dir"
up=$(echo "$enclave" | sed -e 's|/[^/]*|../|g')
ln -s "${up}../public/identity_ca.cert.pem" "$dir/identity_ca.cert.pem"
ln -s "${up}../public/permissions_ca.cert.pem" "$dir/permissions_ca.cert.pem"
ln -s "${up}governance.p7s" "$dir/governance.p7s"
openssl ecparam -name prime256v1 -genkey -noout -out "$dir/key.pem.ec" 2> /dev/null
openssl pkcs8 -topk8 -nocrypt -in "$dir/key.pem.ec" -out "$dir/key.pem"
rm "$dir/key.pem.ec"
# The name's slashes escaped: -subj reads '/' as a field separator.
openssl req -new -key "$dir/key.pem" -subj "/CN=${enclave//\//\\/}" -out "$dir/req.csr" 2> /dev/null
openssl x509 -req -sha256 -in "$dir/req.csr" -CA public/identity_ca.cert.pem \
  -CAkey private/identity_ca.key.pem -CAcreateserial -days 3650 -out "$dir/cert.pem" \
  -extfile <(echo "basicConstraints=CA:FALSE") 2> /dev/null
rm "$dir/req.csr"
topics=""
for t in "$@"; do topics+="<topic>$t</topic>"; done
now=$(date -u +%Y-%m-%dT%H:%M:%S)
later=$(date -u -d "+3650 days" +%Y-%m-%dT%H:%M:%S)
cat > "$dir/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$enclave">
      <subject_name>CN=$enclave</subject_name>
      <validity><not_before>$now</not_before><not_after>$later</not_after></validity>
      <allow_rule>
        <domains><id>$domain</id></domains>
        <publish><topics>$topics</topics></publish>
        <subscribe><topics>$topics</topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
openssl smime -sign -text -in "$dir/permissions.xml" -out "$dir/permissions.p7s" \
  -signer public/permissions_ca.cert.pem -inkey private/permissions_ca.key.pem
