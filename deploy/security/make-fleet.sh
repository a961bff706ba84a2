#!/usr/bin/env bash
# The DDS Security credentials of a fleet: an identity CA and a permissions CA (openssl), one
# identity per vehicle and per cloud service, and the governance and permissions documents,
# signed by the permissions CA (S/MIME). See README.md here.
#   deploy/security/make-fleet.sh --out DIR [--vehicle ID]... [--no-cloud] [--days N]
#                                 [--grant-not-before T] [--grant-not-after T] [--profile FILE.xml]
# --vehicle ID     a vehicle identity (repeatable; default car-1 unless --no-cloud)
# --no-cloud       no cloud identities (map-store, landmark-selector, ingest, summarizer, operator):
#                  adds vehicles to an existing fleet
# --days N         validity of new certificates and of the grants (default 365)
# --grant-not-before / --grant-not-after T   the grants' validity (UTC, YYYY-MM-DDTHH:MM:SS)
#                  instead of now .. now + N days (e.g. an expired grant, for tests)
# --profile FILE   the Cyclone DDS profile the per-identity configurations start from
#                  (default deploy/cyclonedds/loopback.xml)
# The CAs of an existing DIR are reused, so that a re-run adds identities to the same fleet. Per
# identity ID it writes DIR/ID.xml (the profile plus Domain/Security: `--dds DIR/ID.xml` of any
# service or command) and DIR/identities/ID/security.xml (Domain/Security alone: what
# `perennial launch --security DIR` merges into the launch file's profile).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT='' DAYS=365 NOT_BEFORE='' NOT_AFTER='' CLOUD=1 PROFILE=$ROOT/deploy/cyclonedds/loopback.xml
VEHICLES=()
usage() { sed -n 2,18p "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
while (($#)); do
  case $1 in
    --out) OUT=$2; shift 2 ;;
    --vehicle) VEHICLES+=("$2"); shift 2 ;;
    --no-cloud) CLOUD=0; shift ;;
    --days) DAYS=$2; shift 2 ;;
    --grant-not-before) NOT_BEFORE=$2; shift 2 ;;
    --grant-not-after) NOT_AFTER=$2; shift 2 ;;
    --profile) PROFILE=$2; shift 2 ;;
    -h|--help) usage ;;
    *) echo "make-fleet.sh: unknown argument $1" >&2; usage ;;
  esac
done
[[ -n $OUT ]] || { echo "make-fleet.sh: --out DIR is required" >&2; usage; }
command -v openssl > /dev/null || { echo "make-fleet.sh: openssl is missing (apt-get install openssl)" >&2; exit 1; }
[[ $DAYS =~ ^[1-9][0-9]*$ ]] || { echo "make-fleet.sh: --days $DAYS is not a positive whole number" >&2; exit 2; }
[[ -f $PROFILE ]] || { echo "make-fleet.sh: --profile $PROFILE does not exist" >&2; exit 2; }
grep -q '</Domain>' "$PROFILE" || { echo "make-fleet.sh: --profile $PROFILE has no <Domain> element" >&2; exit 2; }
if ((${#VEHICLES[@]} == 0 && CLOUD)); then VEHICLES=(car-1); fi
((${#VEHICLES[@]} > 0 || CLOUD)) || { echo "make-fleet.sh: --no-cloud without --vehicle makes no identity" >&2; exit 2; }
TIME_RE='^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}$'
for t in "$NOT_BEFORE" "$NOT_AFTER"; do
  [[ -z $t || $t =~ $TIME_RE ]] || { echo "make-fleet.sh: grant time '$t' is not YYYY-MM-DDTHH:MM:SS (UTC)" >&2; exit 2; }
done
# Identity names become file names, certificate subjects and DDS partitions (vehicle/ID).
for v in "${VEHICLES[@]}"; do
  [[ $v =~ ^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$ ]] \
    || { echo "make-fleet.sh: vehicle id '$v' must be 1 to 64 letters, digits, '.', '_' or '-'" >&2; exit 2; }
  case $v in
    map-store|landmark-selector|ingest|summarizer|operator)
      echo "make-fleet.sh: vehicle id '$v' is the name of a cloud identity" >&2; exit 2 ;;
  esac
done

mkdir -p "$OUT/ca" "$OUT/identities"
OUT=$(cd "$OUT" && pwd)
CA=$OUT/ca
ORG=Perennial
# P-256 ECDSA: one of the two key types Cyclone's authentication plugin accepts (with RSA-2048),
# and the cheaper handshake.
new_key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2> /dev/null; chmod 600 "$1"; }
new_ca() {  # NAME CN
  if [[ ! -f $CA/$1.pem ]]; then
    new_key "$CA/$1.key"
    openssl req -x509 -new -key "$CA/$1.key" -sha256 -days $((DAYS * 10)) -subj "/O=$ORG/CN=$2" \
      -out "$CA/$1.pem" 2> /dev/null
  fi
}
new_ca identity_ca "Perennial fleet identity CA"
new_ca permissions_ca "Perennial fleet permissions CA"
sign() {  # IN OUT: S/MIME, signed by the permissions CA (what Cyclone's access control verifies)
  openssl smime -sign -in "$1" -text -out "$2" -signer "$CA/permissions_ca.pem" -inkey "$CA/permissions_ca.key"
}

# ---- governance: one for the whole fleet ----
# Every participant authenticates (no unauthenticated participant is matched), joins only with a
# grant, and discovers over the secure built-in endpoints (encrypted); the map (versions,
# snapshots, deltas, commits) and the downlink (selections) are encrypted, every other payload
# is only authenticated by its participant (rtps NONE: the cost stays on the two topics that
# carry the map).
cat > "$OUT/governance.xml" <<'EOF'
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>perennial/map/*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>false</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
        <topic_rule>
          <topic_expression>perennial/localization/selection</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>false</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>false</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>NONE</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$OUT/governance.xml" "$OUT/governance.p7s"

# ---- permissions: one grant per identity ----
NOW=$(date -u +%s)
NOT_BEFORE=${NOT_BEFORE:-$(date -u -d "@$NOW" +%Y-%m-%dT%H:%M:%S)}
NOT_AFTER=${NOT_AFTER:-$(date -u -d "@$((NOW + DAYS * 86400))" +%Y-%m-%dT%H:%M:%S)}
# rule KIND PARTITION TOPIC...: a <publish> or <subscribe> of the topics in one partition ("" is the
# default partition, which is what a rule without <partitions> covers).
rule() {
  local kind=$1 partition=$2
  shift 2
  echo "      <$kind>"
  echo "        <topics>"
  for t in "$@"; do echo "          <topic>$t</topic>"; done
  echo "        </topics>"
  [[ -z $partition ]] || echo "        <partitions><partition>$partition</partition></partitions>"
  echo "      </$kind>"
}
STATUS=perennial/service/status
# The map replica of the selector, ingest and summarizer (services/common/map_replica.h).
replica() { rule publish "" perennial/map/request; rule subscribe "" perennial/map/version perennial/map/chunk; }
# The commit sender of ingest and the summarizer (services/common/commit_sender.h).
committer() { rule publish "" perennial/map/commit; rule subscribe "" perennial/map/commit_result; }
# The topics of libs/dds/include/perennial/dds/topics.h each identity may use. A vehicle's own
# services and tools (camera front-end, odometry, pose solver; play, upload) share its identity
# and talk among themselves in its partition; towards the cloud it publishes its requests, poses
# and sortie uploads and reads its downlink and upload status, all in vehicle/ID only.
grant_rules() {  # ID
  case $1 in
    map-store)
      rule publish "" perennial/map/version perennial/map/chunk perennial/map/commit_result "$STATUS"
      rule subscribe "" perennial/map/request perennial/map/commit ;;
    landmark-selector)
      rule subscribe "vehicle/*" perennial/localization/request
      rule publish "vehicle/*" perennial/localization/selection
      replica
      rule publish "" "$STATUS" ;;
    ingest)
      rule subscribe "vehicle/*" perennial/upload/chunk
      rule publish "vehicle/*" perennial/upload/status
      rule publish "" perennial/summarize/request
      rule subscribe "" perennial/summarize/result
      replica
      committer
      rule publish "" "$STATUS" ;;
    summarizer)
      rule subscribe "" perennial/summarize/request
      rule publish "" perennial/summarize/result
      replica
      committer
      rule publish "" "$STATUS" ;;
    operator)  # perennial status: every service's health, and the map's version
      rule subscribe "" "$STATUS" perennial/map/version ;;
    *)  # a vehicle
      local sensors=(perennial/vehicle/features perennial/vehicle/odometry perennial/vehicle/wheel_odometry
                     perennial/vehicle/imu perennial/vehicle/images perennial/vehicle/rig perennial/vehicle/fix
                     perennial/vehicle/gnss perennial/vehicle/link)
      rule publish "vehicle/$1" perennial/localization/request perennial/localization/pose perennial/upload/chunk \
        "${sensors[@]}"
      rule subscribe "vehicle/$1" perennial/localization/selection perennial/localization/pose \
        perennial/upload/status "${sensors[@]}"
      rule publish "" "$STATUS"
      rule subscribe "" "$STATUS" perennial/map/version ;;
  esac
}
subject() { echo "CN=$1,O=$ORG"; }

identity() {  # ID
  local id=$1 dir=$OUT/identities/$1
  mkdir -p "$dir"
  if [[ ! -f $dir/cert.pem ]]; then
    new_key "$dir/key.pem"
    openssl req -new -key "$dir/key.pem" -subj "/O=$ORG/CN=$id" -out "$dir/cert.csr" 2> /dev/null
    openssl x509 -req -in "$dir/cert.csr" -CA "$CA/identity_ca.pem" -CAkey "$CA/identity_ca.key" -CAcreateserial \
      -sha256 -days "$DAYS" -out "$dir/cert.pem" 2> /dev/null
    rm -f "$dir/cert.csr"
  fi
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"'
    echo '     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">'
    echo '  <permissions>'
    echo "    <grant name=\"$id\">"
    echo "      <subject_name>$(subject "$id")</subject_name>"
    echo "      <validity><not_before>$NOT_BEFORE</not_before><not_after>$NOT_AFTER</not_after></validity>"
    echo '      <allow_rule>'
    echo '      <domains><id_range><min>0</min><max>230</max></id_range></domains>'
    grant_rules "$id"
    echo '      </allow_rule>'
    echo '      <default>DENY</default>'
    echo '    </grant>'
    echo '  </permissions>'
    echo '</dds>'
  } > "$dir/permissions.xml"
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
  local security
  security=$(cat <<EOF
    <Security>
      <Authentication>
        <IdentityCA>file:$CA/identity_ca.pem</IdentityCA>
        <IdentityCertificate>file:$dir/cert.pem</IdentityCertificate>
        <PrivateKey>file:$dir/key.pem</PrivateKey>
      </Authentication>
      <AccessControl>
        <PermissionsCA>file:$CA/permissions_ca.pem</PermissionsCA>
        <Governance>file:$OUT/governance.p7s</Governance>
        <Permissions>file:$dir/permissions.p7s</Permissions>
      </AccessControl>
    </Security>
EOF
)
  {
    echo "<!-- DDS Security of identity $id ($(subject "$id")), written by deploy/security/make-fleet.sh: merged"
    echo "     into a launch file's profile by perennial launch --security $OUT -->"
    echo '<CycloneDDS xmlns="https://cdds.io/config"><Domain id="any">'
    echo "$security"
    echo '</Domain></CycloneDDS>'
  } > "$dir/security.xml"
  # The profile with the Security element before its </Domain> (one Domain element per profile).
  SECURITY=$security awk -v id="$id" -v profile="$PROFILE" '
    !done && /<\/Domain>/ { sub(/<\/Domain>/, ENVIRON["SECURITY"] "\n  </Domain>"); done = 1 }
    { print }
    NR == 1 && /^<\?xml/ { print "<!-- " profile " with the DDS Security of identity " id ", written by deploy/security/make-fleet.sh -->" }
  ' "$PROFILE" > "$OUT/$id.xml"
  echo "$id"
}

IDS=("${VEHICLES[@]}")
((CLOUD)) && IDS+=(map-store landmark-selector ingest summarizer operator)
made=()
for id in "${IDS[@]}"; do made+=("$(identity "$id")"); done
printf 'make-fleet.sh: %s: identities %s; grants valid %s to %s (UTC)\n' "$OUT" "${made[*]}" "$NOT_BEFORE" "$NOT_AFTER" >&2
