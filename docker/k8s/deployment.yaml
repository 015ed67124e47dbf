# uavplan Deployment: stateless replicas behind the Service; the HPA sets the count.
# One uvicorn worker per pod (UAVPLAN_WORKERS=1) and scale out with replicas: the
# scheduler and the HPA then see the real load, and a crash takes one worker only.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: uavplan
  labels:
    app.kubernetes.io/name: uavplan
    app.kubernetes.io/component: api
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: uavplan
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: uavplan
        app.kubernetes.io/component: api
    spec:
      automountServiceAccountToken: false
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: uavplan
      containers:
        - name: uavplan
          # Replace with your registry's path, e.g. registry.example.com/uavplan:0.1.0
          image: uavplan:0.1.0
          imagePullPolicy: IfNotPresent
          ports:
            - name: http
              containerPort: 8000
              protocol: TCP
          env:
            - name: UAVPLAN_PORT
              value: "8000"
            - name: UAVPLAN_WORKERS
              value: "1"
            - name: UAVPLAN_LOG_LEVEL
              value: info
            # Concurrent solves per worker: match the CPU limit below (the app's default,
            # the CPU count, would be the node's cores, not this pod's share).
            - name: UAVPLAN_SOLVER_THREADS
              value: "1"
            # Trust X-Forwarded-* from the cluster's ingress/load balancer.
            - name: UAVPLAN_FORWARDED_ALLOW_IPS
              value: "*"
            - name: UAVPLAN_API_KEY
              valueFrom:
                secretKeyRef:
                  name: uavplan
                  key: api-key
                  optional: true
          # Further settings (request limits and the like) as UAVPLAN_* variables
          # from an optional ConfigMap named uavplan.
          envFrom:
            - configMapRef:
                name: uavplan
                optional: true
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              cpu: "1"
              memory: 512Mi
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 30
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            privileged: false
            capabilities:
              drop:
                - ALL
          volumeMounts:
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: tmp
          emptyDir:
            medium: Memory
            sizeLimit: 64Mi
