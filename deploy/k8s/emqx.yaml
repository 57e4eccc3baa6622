# The MQTT broker cluster for scale-out: EMQX 5.8 (Apache-2.0; later releases need a licence to cluster), three
# nodes in a StatefulSet that find each other through the headless Service's DNS SRV records. A cluster shares
# subscriptions (a $share group spans every node), retained messages and sessions (a client may reconnect to
# any node). Users come from Secret inus-emqx-auth (users.csv, acl.conf), written by
# `python -m deploy.k8s.emqx_auth` from the same accounts and topic rules as Mosquitto's (broker/).
apiVersion: v1
kind: ConfigMap
metadata:
  name: inus-emqx-config
  labels:
    app.kubernetes.io/name: emqx
data:
  emqx.conf: |
    cluster {
      discovery_strategy = dns
      dns {
        record_type = srv
      }
    }
    mqtt {
      max_packet_size = 16MB
      max_mqueue_len = 10000
      shared_subscription_strategy = round_robin
    }
    broker {
      # Each camera's detections and tracks stay on one localization worker, each object's fixes on one back
      # end: their motion filters see a whole track. Detection frames have no state and go round robin.
      shared_subscription_group {
        localization { strategy = hash_topic }
        backend { strategy = hash_topic }
      }
    }
    listeners.tcp.default {
      bind = "0.0.0.0:1883"
    }
    listeners.ssl.default {
      bind = "0.0.0.0:8883"
      ssl_options {
        certfile = "/opt/emqx/etc/inus/tls/tls.crt"
        keyfile = "/opt/emqx/etc/inus/tls/tls.key"
        versions = ["tlsv1.3", "tlsv1.2"]
      }
    }
    listeners.ws.default {
      enable = false
    }
    listeners.wss.default {
      enable = false
    }
    authentication = [
      {
        mechanism = password_based
        backend = built_in_database
        user_id_type = username
        password_hash_algorithm { name = sha256, salt_position = suffix }
        bootstrap_file = "/opt/emqx/etc/inus/auth/users.csv"
        bootstrap_type = plain
      }
    ]
    authorization {
      no_match = deny
      deny_action = ignore
      cache { enable = true }
      sources = [
        { type = file, enable = true, path = "/opt/emqx/etc/inus/auth/acl.conf" }
      ]
    }
    dashboard {
      listeners.http { bind = 18083 }
    }
---
apiVersion: v1
kind: Service
metadata:
  name: emqx-headless
  labels:
    app.kubernetes.io/name: emqx
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: emqx
  ports:
    - name: ekka
      port: 4370
      targetPort: ekka
    - name: gen-rpc
      port: 5369
      targetPort: gen-rpc
---
# The address every client uses: MQTT_URL=mqtt://broker:1883 inside the cluster.
apiVersion: v1
kind: Service
metadata:
  name: broker
  labels:
    app.kubernetes.io/name: emqx
spec:
  selector:
    app.kubernetes.io/name: emqx
  ports:
    - name: mqtt
      port: 1883
      targetPort: mqtt
    - name: mqtts
      port: 8883
      targetPort: mqtts
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: emqx
  labels:
    app.kubernetes.io/name: emqx
spec:
  serviceName: emqx-headless
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: emqx
  template:
    metadata:
      labels:
        app.kubernetes.io/name: emqx
    spec:
      enableServiceLinks: false
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
        fsGroup: 1000
        seccompProfile:
          type: RuntimeDefault
      affinity:
        podAntiAffinity:
          preferredDuringSchedulingIgnoredDuringExecution:
            - weight: 100
              podAffinityTerm:
                topologyKey: kubernetes.io/hostname
                labelSelector:
                  matchLabels:
                    app.kubernetes.io/name: emqx
      containers:
        - name: emqx
          image: emqx/emqx:5.8.6
          ports:
            - {name: mqtt, containerPort: 1883}
            - {name: mqtts, containerPort: 8883}
            - {name: dashboard, containerPort: 18083}
            - {name: ekka, containerPort: 4370}
            - {name: gen-rpc, containerPort: 5369}
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef: {fieldPath: metadata.name}
            - name: POD_NAMESPACE
              valueFrom:
                fieldRef: {fieldPath: metadata.namespace}
            - name: EMQX_NODE__NAME
              value: emqx@$(POD_NAME).emqx-headless.$(POD_NAMESPACE).svc.cluster.local
            - name: EMQX_CLUSTER__DNS__NAME
              value: emqx-headless.$(POD_NAMESPACE).svc.cluster.local
            - name: EMQX_NODE__COOKIE
              valueFrom:
                secretKeyRef: {name: inus-emqx, key: EMQX_NODE__COOKIE}
            - name: EMQX_DASHBOARD__DEFAULT_PASSWORD
              valueFrom:
                secretKeyRef: {name: inus-emqx, key: EMQX_DASHBOARD__DEFAULT_PASSWORD}
          readinessProbe:
            httpGet:
              path: /status
              port: dashboard
            initialDelaySeconds: 10
            periodSeconds: 5
          livenessProbe:
            httpGet:
              path: /status
              port: dashboard
            initialDelaySeconds: 60
            periodSeconds: 30
            failureThreshold: 4
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {cpu: "2", memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - {name: data, mountPath: /opt/emqx/data}
            - {name: config, mountPath: /opt/emqx/etc/emqx.conf, subPath: emqx.conf, readOnly: true}
            - {name: auth, mountPath: /opt/emqx/etc/inus/auth, readOnly: true}
            - {name: tls, mountPath: /opt/emqx/etc/inus/tls, readOnly: true}
      volumes:
        - name: config
          configMap:
            name: inus-emqx-config
        - name: auth
          secret:
            secretName: inus-emqx-auth
        - name: tls
          secret:
            secretName: inus-broker-tls
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 5Gi
---
# Keep a quorum of broker nodes through voluntary disruptions (node drains, upgrades).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: emqx
  labels:
    app.kubernetes.io/name: emqx
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: emqx
